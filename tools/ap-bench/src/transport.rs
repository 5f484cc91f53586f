//! The transports one hop is measured over: each gives a `ping` side and an `echo` side that send
//! a payload of a given size and wait for the other's.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use anyhow::{Context, bail};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use runtime::channel::{
    self, ChannelOptions, Created, Ipc, Receiver, Sender, SliceReceiver, SliceSender,
};

/// What is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Case {
    /// A cache line passed between two cores: the floor any hop stands on.
    Floor,
    RawPoll,
    RawEvent,
    OursPoll,
    OursEvent,
    Unix,
    Tcp,
}

impl Case {
    pub const ALL: [Case; 7] = [
        Case::Floor,
        Case::RawPoll,
        Case::RawEvent,
        Case::OursPoll,
        Case::OursEvent,
        Case::Unix,
        Case::Tcp,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Case::Floor => "cache-line ping-pong",
            Case::RawPoll => "iceoryx2 raw, busy-poll",
            Case::RawEvent => "iceoryx2 raw, WaitSet",
            Case::OursPoll => "our channels, busy-poll",
            Case::OursEvent => "our channels, WaitSet",
            Case::Unix => "Unix socket, blocking",
            Case::Tcp => "TCP loopback, blocking",
        }
    }

    pub fn arg(self) -> &'static str {
        match self {
            Case::Floor => "floor",
            Case::RawPoll => "raw-poll",
            Case::RawEvent => "raw-event",
            Case::OursPoll => "ours-poll",
            Case::OursEvent => "ours-event",
            Case::Unix => "unix",
            Case::Tcp => "tcp",
        }
    }

    pub fn parse(s: &str) -> Option<Case> {
        Case::ALL.into_iter().find(|c| c.arg() == s)
    }

    /// Round trips timed together, so the clock's own cost stays small against the hop.
    pub fn chunk(self) -> u32 {
        match self {
            Case::Floor => 64,
            Case::RawPoll | Case::OursPoll => 8,
            _ => 1,
        }
    }
}

/// The payload sizes measured: a small message, a page, a 640×480 RGB picture.
pub const PAYLOADS: [usize; 3] = [64, 4096, 640 * 480 * 3];

/// One side of a hop: sends the payload (stamped with `seq`) and takes the other side's.
pub trait Hop {
    fn send(&self, seq: u64) -> anyhow::Result<()>;
    /// The next payload's sequence number, if one is there.
    fn try_recv(&self) -> anyhow::Result<Option<u64>>;
    /// The listener to wait on, for the event-driven cases.
    fn listener(&self) -> Option<&Listener<Ipc>> {
        None
    }
    /// Blocks for the next payload (sockets).
    fn blocking_recv(&self) -> anyhow::Result<Option<u64>> {
        Ok(None)
    }
}

/// Waits for the next payload the way the case does: spinning, in a WaitSet, or blocking.
pub struct Waiter<'h> {
    hop: &'h dyn Hop,
    waitset: Option<WaitSet<Ipc>>,
}

impl<'h> Waiter<'h> {
    pub fn new(hop: &'h dyn Hop) -> anyhow::Result<Self> {
        let waitset = match hop.listener() {
            Some(_) => Some(WaitSetBuilder::new().create::<Ipc>()?),
            None => None,
        };
        Ok(Self { hop, waitset })
    }

    /// Runs `body` with a `recv` that waits as the case does; the WaitSet attachment is made once.
    pub fn run<T>(
        &self,
        body: impl FnOnce(&dyn Fn() -> anyhow::Result<u64>) -> anyhow::Result<T>,
    ) -> anyhow::Result<T> {
        let hop = self.hop;
        match (&self.waitset, hop.listener()) {
            (Some(ws), Some(listener)) => {
                let guard = ws.attach_notification(listener)?;
                let recv = || -> anyhow::Result<u64> {
                    loop {
                        if let Some(seq) = hop.try_recv()? {
                            return Ok(seq);
                        }
                        ws.wait_and_process_once(|id| {
                            if id.has_event_from(&guard) {
                                let _ = listener.try_wait(|_| {});
                            }
                            CallbackProgression::Stop
                        })?;
                    }
                };
                body(&recv)
            }
            _ => {
                let recv = || -> anyhow::Result<u64> {
                    loop {
                        if let Some(seq) = hop.blocking_recv()? {
                            return Ok(seq);
                        }
                        if let Some(seq) = hop.try_recv()? {
                            return Ok(seq);
                        }
                        std::hint::spin_loop();
                    }
                };
                body(&recv)
            }
        }
    }
}

// -------------------------------------------------------------------------------- floor

/// Two threads on two cores bouncing one cache line (coherence costs the same between processes).
pub fn floor_round_trips(pong_core: usize) -> Arc<AtomicU64> {
    let line = Arc::new(AtomicU64::new(0));
    let other = Arc::clone(&line);
    std::thread::spawn(move || {
        pin(pong_core);
        let mut expect = 1;
        // Answers every odd value with the next even one, until told to stop (u64::MAX).
        loop {
            let v = other.load(Ordering::Acquire);
            if v == u64::MAX {
                return;
            }
            if v == expect {
                other.store(v + 1, Ordering::Release);
                expect += 2;
            }
            std::hint::spin_loop();
        }
    });
    line
}

/// Pins the calling thread to `core`. (Not looked up in `get_core_ids`, which lists only the
/// cores the caller may already use: a child of a pinned process would find just its parent's.)
pub fn pin(core: usize) -> bool {
    core_affinity::set_for_current(core_affinity::CoreId { id: core })
}

// -------------------------------------------------------------------------------- payloads

/// A fixed-size payload of `N` bytes, the first eight of them its sequence number.
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[repr(C)]
pub struct Fixed<const N: usize> {
    seq: u64,
    data: [u8; N],
}

/// Bytes and a number: nothing for a reader to check.
impl<const N: usize> ipc_types::wire::Checked for Fixed<N> {}

impl<const N: usize> Fixed<N> {
    fn new(seq: u64) -> Self {
        Self {
            seq,
            data: [seq as u8; N],
        }
    }
}

pub type P64 = Fixed<56>;
pub type P4K = Fixed<4088>;

/// The service names of one run; `ping` goes from the initiator to the echo, `pong` back.
pub fn names(run: &str) -> (String, String) {
    (format!("bench/{run}/ping"), format!("bench/{run}/pong"))
}

/// Creates the services of one run (the initiator does, as the launcher would).
pub fn create(node: &Node<Ipc>, run: &str, payload: usize) -> anyhow::Result<Created> {
    let mut keep = Created::default();
    let o = ChannelOptions {
        max_publishers: 1,
        max_subscribers: 1,
        buffer: 4,
        history: 0,
        max_slice_len: payload,
    };
    for name in [names(run).0, names(run).1] {
        match payload {
            64 => channel::create::<P64>(node, &name, o, &mut keep)?,
            4096 => channel::create::<P4K>(node, &name, o, &mut keep)?,
            _ => channel::create_slice::<u64, u8>(node, &name, o, &mut keep)?,
        }
    }
    Ok(keep)
}

// -------------------------------------------------------------------------------- raw iceoryx2

enum RawTx {
    P64(Publisher<Ipc, P64, ()>),
    P4K(Publisher<Ipc, P4K, ()>),
    Slice(Publisher<Ipc, [u8], u64>, Vec<u8>),
}

enum RawRx {
    P64(Subscriber<Ipc, P64, ()>),
    P4K(Subscriber<Ipc, P4K, ()>),
    Slice(Subscriber<Ipc, [u8], u64>),
}

/// iceoryx2 used directly, as its examples do.
pub struct Raw {
    tx: RawTx,
    rx: RawRx,
    wake: Option<(Notifier<Ipc>, Listener<Ipc>)>,
}

impl Raw {
    pub fn open(
        node: &Node<Ipc>,
        out: &str,
        inp: &str,
        payload: usize,
        event: bool,
    ) -> anyhow::Result<Self> {
        let sn = |n: &str| ServiceName::new(n).map_err(|e| anyhow::anyhow!("{e:?}"));
        let (tx, rx) = match payload {
            64 => (
                RawTx::P64(
                    node.service_builder(&sn(out)?)
                        .publish_subscribe::<P64>()
                        .open()?
                        .publisher_builder()
                        .create()?,
                ),
                RawRx::P64(
                    node.service_builder(&sn(inp)?)
                        .publish_subscribe::<P64>()
                        .open()?
                        .subscriber_builder()
                        .create()?,
                ),
            ),
            4096 => (
                RawTx::P4K(
                    node.service_builder(&sn(out)?)
                        .publish_subscribe::<P4K>()
                        .open()?
                        .publisher_builder()
                        .create()?,
                ),
                RawRx::P4K(
                    node.service_builder(&sn(inp)?)
                        .publish_subscribe::<P4K>()
                        .open()?
                        .subscriber_builder()
                        .create()?,
                ),
            ),
            n => (
                RawTx::Slice(
                    node.service_builder(&sn(out)?)
                        .publish_subscribe::<[u8]>()
                        .user_header::<u64>()
                        .open()?
                        .publisher_builder()
                        .initial_max_slice_len(n)
                        .create()?,
                    vec![7u8; n],
                ),
                RawRx::Slice(
                    node.service_builder(&sn(inp)?)
                        .publish_subscribe::<[u8]>()
                        .user_header::<u64>()
                        .open()?
                        .subscriber_builder()
                        .create()?,
                ),
            ),
        };
        let wake = if event {
            let notifier = node
                .service_builder(&sn(out)?)
                .event()
                .open()?
                .notifier_builder()
                .create()?;
            let listener = node
                .service_builder(&sn(inp)?)
                .event()
                .open()?
                .listener_builder()
                .create()?;
            Some((notifier, listener))
        } else {
            None
        };
        Ok(Self { tx, rx, wake })
    }
}

impl Hop for Raw {
    fn try_recv(&self) -> anyhow::Result<Option<u64>> {
        Ok(match &self.rx {
            RawRx::P64(s) => s.receive()?.map(|x| x.payload().seq),
            RawRx::P4K(s) => s.receive()?.map(|x| x.payload().seq),
            RawRx::Slice(s) => s.receive()?.map(|x| *x.user_header()),
        })
    }

    fn listener(&self) -> Option<&Listener<Ipc>> {
        self.wake.as_ref().map(|(_, l)| l)
    }

    fn send(&self, seq: u64) -> anyhow::Result<()> {
        match &self.tx {
            RawTx::P64(p) => {
                p.loan_uninit()?.write_payload(P64::new(seq)).send()?;
            }
            RawTx::P4K(p) => {
                p.loan_uninit()?.write_payload(P4K::new(seq)).send()?;
            }
            RawTx::Slice(p, body) => {
                let mut s = p.loan_slice_uninit(body.len())?;
                *s.user_header_mut() = seq;
                s.write_from_slice(body).send()?;
            }
        }
        if let Some((n, _)) = &self.wake {
            n.notify()?;
        }
        Ok(())
    }
}

// -------------------------------------------------------------------------------- ours

enum OursTx {
    P64(Sender<P64>),
    P4K(Sender<P4K>),
    Slice(SliceSender<u64>, Vec<u8>),
}

enum OursRx {
    P64(Receiver<P64>),
    P4K(Receiver<P4K>),
    Slice(SliceReceiver<u64>),
}

/// The typed channels of `runtime::channel`, the code the services use.
pub struct Ours {
    tx: OursTx,
    rx: OursRx,
    event: bool,
}

impl Ours {
    pub fn open(
        node: &Node<Ipc>,
        out: &str,
        inp: &str,
        payload: usize,
        event: bool,
    ) -> anyhow::Result<Self> {
        let (tx, rx) = match payload {
            64 => (
                OursTx::P64(Sender::open(node, out)?),
                OursRx::P64(Receiver::open(node, inp)?),
            ),
            4096 => (
                OursTx::P4K(Sender::open(node, out)?),
                OursRx::P4K(Receiver::open(node, inp)?),
            ),
            n => (
                OursTx::Slice(SliceSender::open(node, out, n)?, vec![7u8; n]),
                OursRx::Slice(SliceReceiver::open(node, inp)?),
            ),
        };
        Ok(Self { tx, rx, event })
    }
}

impl Hop for Ours {
    fn listener(&self) -> Option<&Listener<Ipc>> {
        self.event.then(|| match &self.rx {
            OursRx::P64(r) => r.listener(),
            OursRx::P4K(r) => r.listener(),
            OursRx::Slice(r) => r.listener(),
        })
    }

    fn try_recv(&self) -> anyhow::Result<Option<u64>> {
        let mut got = None;
        match &self.rx {
            OursRx::P64(r) => r.try_receive(|p| got = Some(p.seq))?,
            OursRx::P4K(r) => r.try_receive(|p| got = Some(p.seq))?,
            OursRx::Slice(r) => r.try_receive(|h, _| got = Some(*h))?,
        };
        Ok(got)
    }

    fn send(&self, seq: u64) -> anyhow::Result<()> {
        let event = self.event;
        match &self.tx {
            OursTx::P64(s) if event => s.send(P64::new(seq)).map(drop)?,
            OursTx::P64(s) => s.publish(P64::new(seq)).map(drop)?,
            OursTx::P4K(s) if event => s.send(P4K::new(seq)).map(drop)?,
            OursTx::P4K(s) => s.publish(P4K::new(seq)).map(drop)?,
            OursTx::Slice(s, body) if event => s.send(seq, body).map(drop)?,
            OursTx::Slice(s, body) => s.publish(seq, body).map(drop)?,
        }
        Ok(())
    }
}

// -------------------------------------------------------------------------------- sockets

/// A blocking stream socket (what the thesis's components used).
pub struct Stream<S: Read + Write> {
    s: std::cell::RefCell<(S, Vec<u8>)>,
}

impl<S: Read + Write> Stream<S> {
    pub fn new(s: S, payload: usize) -> Self {
        Self {
            s: std::cell::RefCell::new((s, vec![7u8; payload.max(8)])),
        }
    }
}

impl<S: Read + Write> Hop for Stream<S> {
    fn send(&self, seq: u64) -> anyhow::Result<()> {
        let mut g = self.s.borrow_mut();
        let (s, buf) = &mut *g;
        buf[..8].copy_from_slice(&seq.to_le_bytes());
        s.write_all(buf)?;
        Ok(())
    }

    fn try_recv(&self) -> anyhow::Result<Option<u64>> {
        Ok(None)
    }

    fn blocking_recv(&self) -> anyhow::Result<Option<u64>> {
        let mut g = self.s.borrow_mut();
        let (s, buf) = &mut *g;
        s.read_exact(buf)?;
        let mut seq = [0u8; 8];
        seq.copy_from_slice(&buf[..8]);
        Ok(Some(u64::from_le_bytes(seq)))
    }
}

pub fn unix_listener(path: &Path) -> anyhow::Result<UnixListener> {
    UnixListener::bind(path).with_context(|| format!("binding {}", path.display()))
}

pub fn unix_connect(path: &Path) -> anyhow::Result<UnixStream> {
    for _ in 0..200 {
        if let Ok(s) = UnixStream::connect(path) {
            return Ok(s);
        }
        std::thread::yield_now();
    }
    bail!("cannot connect to {}", path.display())
}

pub fn tcp_listener() -> anyhow::Result<TcpListener> {
    Ok(TcpListener::bind("127.0.0.1:0")?)
}

pub fn tcp_connect(port: u16) -> anyhow::Result<TcpStream> {
    let s = TcpStream::connect(("127.0.0.1", port))?;
    s.set_nodelay(true)?;
    Ok(s)
}
