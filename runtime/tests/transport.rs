//! The payloads really cross iceoryx2: a fixed payload and a header + `[u8]` slice, each in a domain
//! of its own that is gone when the test ends.

use iceoryx2::prelude::*;
use ipc_types::Name;
use ipc_types::pool::{PoolCommand, PoolCommandKind, TargetArg};
use ipc_types::ptu::{ImageHeader, PixelFormat};
use runtime::domain;

/// A domain of the test's own; its shared memory is removed when it goes out of scope.
struct TestDomain {
    config: iceoryx2::config::Config,
    prefix: String,
    _root: tempfile::TempDir,
}

impl Drop for TestDomain {
    fn drop(&mut self) {
        let _ = domain::remove_leftovers(&self.prefix);
    }
}

impl TestDomain {
    /// A node of this domain.
    fn node(&self) -> Node<ipc::Service> {
        NodeBuilder::new()
            .config(&self.config)
            .create::<ipc::Service>()
            .expect("node")
    }
}

fn test_domain(tag: &str) -> TestDomain {
    let root = tempfile::tempdir().expect("tmp");
    let prefix = format!("aptest_{tag}_{}", std::process::id());
    TestDomain {
        config: domain::config(&prefix, root.path()).expect("domain"),
        prefix,
        _root: root,
    }
}

#[test]
fn a_pool_command_arrives_as_it_was_sent() {
    let d = test_domain("pool");
    let node = d.node();
    let service = node
        .service_builder(&ServiceName::new("ap/test/base/pool/command").expect("name"))
        .publish_subscribe::<PoolCommand>()
        .create()
        .expect("service");
    let publisher = service.publisher_builder().create().expect("publisher");
    let subscriber = service.subscriber_builder().create().expect("subscriber");

    let mut cmd = PoolCommand {
        id: 42,
        sender: Name::new("apctl"),
        kind: PoolCommandKind::AddTask.into(),
        file: "TextureWallSegment.xml".into(),
        instances: 3,
        ..Default::default()
    };
    cmd.targets
        .push(TargetArg {
            name: "segment".into(),
            object: 17,
        })
        .expect("room for a target");
    publisher.send_copy(cmd.clone()).expect("send");
    let sample = subscriber.receive().expect("receive").expect("one sample");
    assert_eq!(*sample.payload(), cmd);
    assert_eq!(sample.payload().targets[0].object, 17);
}

#[test]
fn the_domain_leaves_no_shared_memory_behind() {
    let prefix;
    {
        let d = test_domain("clean");
        prefix = d.prefix.clone();
        let node = d.node();
        drop(node);
    }
    let left: Vec<_> = std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.filter_map(|e| e.ok())
                .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
                .collect()
        })
        .unwrap_or_default();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn a_picture_arrives_with_its_header() {
    let d = test_domain("image");
    let node = d.node();
    let service = node
        .service_builder(&ServiceName::new("ap/test/ptu/image").expect("name"))
        .publish_subscribe::<[u8]>()
        .user_header::<ImageHeader>()
        .create()
        .expect("service");
    let header = ImageHeader {
        id: 7,
        width: 64,
        height: 48,
        format: PixelFormat::Rgb8.into(),
        ..Default::default()
    };
    let publisher = service
        .publisher_builder()
        .initial_max_slice_len(header.payload_len())
        .create()
        .expect("publisher");
    let subscriber = service.subscriber_builder().create().expect("subscriber");

    let mut sample = publisher
        .loan_slice_uninit(header.payload_len())
        .expect("loan");
    *sample.user_header_mut() = header;
    let sample = sample.write_from_fn(|i| (i % 251) as u8);
    sample.send().expect("send");

    let got = subscriber.receive().expect("receive").expect("one sample");
    assert_eq!(*got.user_header(), header);
    assert_eq!(got.payload().len(), 64 * 48 * 3);
    assert!(
        got.payload()
            .iter()
            .enumerate()
            .all(|(i, b)| *b == (i % 251) as u8)
    );
}

#[test]
fn a_late_reader_of_a_state_channel_gets_the_latest_sample() {
    use runtime::channel::{self, ChannelOptions, Created, Receiver, Sender};
    let d = test_domain("history");
    let node = d.node();
    let mut keep = Created::default();
    channel::create::<ipc_types::Stamp>(&node, "ap/test/state", ChannelOptions::STATE, &mut keep)
        .expect("created");
    let tx: Sender<ipc_types::Stamp> = Sender::open(&node, "ap/test/state").expect("sender");
    tx.send(ipc_types::Stamp { nanos: 7 }).expect("sent");
    for reader in 0..3 {
        let rx: Receiver<ipc_types::Stamp> =
            Receiver::open(&node, "ap/test/state").expect("receiver");
        tx.refresh().expect("refresh");
        let mut got = None;
        rx.wait_until(std::time::Duration::from_secs(2), |s| {
            got = Some(s.nanos);
            true
        })
        .expect("waited");
        assert_eq!(got, Some(7), "reader {reader}");
    }
}

#[test]
fn a_late_reader_of_a_state_slice_channel_gets_the_latest_sample() {
    use runtime::channel::{self, ChannelOptions, Created, SliceReceiver, SliceSender};
    let d = test_domain("slicehistory");
    let node = d.node();
    let mut keep = Created::default();
    channel::create_slice::<ipc_types::Stamp, u8>(
        &node,
        "ap/test/listing",
        ChannelOptions::STATE,
        &mut keep,
    )
    .expect("created");
    let tx: SliceSender<ipc_types::Stamp> =
        SliceSender::open(&node, "ap/test/listing", 16).expect("sender");
    tx.send(ipc_types::Stamp { nanos: 7 }, b"hello")
        .expect("sent");
    let rx: SliceReceiver<ipc_types::Stamp> =
        SliceReceiver::open(&node, "ap/test/listing").expect("receiver");
    tx.refresh().expect("refresh");
    let mut got = None;
    rx.wait_until(std::time::Duration::from_secs(2), |h, b| {
        got = Some((h.nanos, b.to_vec()));
        true
    })
    .expect("waited");
    assert_eq!(got, Some((7, b"hello".to_vec())));
}

#[test]
fn a_reader_of_the_latest_sees_only_the_newest_sample_after_a_long_sleep() {
    use runtime::channel::{
        self, ChannelOptions, Created, Polled, Sender, SlicePolled, SliceSender,
    };
    let d = test_domain("latest");
    let node = d.node();
    let mut keep = Created::default();
    channel::create::<ipc_types::Stamp>(&node, "ap/test/clock", ChannelOptions::STATE, &mut keep)
        .expect("created");
    channel::create_slice::<ipc_types::Stamp, u8>(
        &node,
        "ap/test/snapshot",
        ChannelOptions::STATE,
        &mut keep,
    )
    .expect("created");
    let latest: Polled<ipc_types::Stamp> = Polled::latest(&node, "ap/test/clock").expect("latest");
    let every: Polled<ipc_types::Stamp> = Polled::open(&node, "ap/test/clock").expect("every");
    let snapshot: SlicePolled<ipc_types::Stamp, u8> =
        SlicePolled::latest(&node, "ap/test/snapshot").expect("latest slice");
    let tx: Sender<ipc_types::Stamp> = Sender::open(&node, "ap/test/clock").expect("sender");
    let stx: SliceSender<ipc_types::Stamp> =
        SliceSender::open(&node, "ap/test/snapshot", 16).expect("slice sender");
    for nanos in 1..=6 {
        tx.send(ipc_types::Stamp { nanos }).expect("sent");
        stx.send(ipc_types::Stamp { nanos }, &[nanos as u8; 3])
            .expect("sent");
    }
    let mut seen = Vec::new();
    latest.drain(|s| seen.push(s.nanos)).expect("drained");
    assert_eq!(seen, [6], "the latest reader takes the newest sample only");
    let mut seen = Vec::new();
    every.drain(|s| seen.push(s.nanos)).expect("drained");
    let buffer = ChannelOptions::STATE.buffer as u64;
    let oldest_kept = 6 - buffer + 1;
    assert_eq!(
        seen,
        (oldest_kept..=6).collect::<Vec<_>>(),
        "a plain reader takes every sample its buffer kept"
    );
    let mut seen = Vec::new();
    snapshot
        .drain(|h, b| seen.push((h.nanos, b.to_vec())))
        .expect("drained");
    assert_eq!(seen, [(6, vec![6u8; 3])]);
}
