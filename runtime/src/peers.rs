//! Which of a service's peers have died, learnt the moment they do (ARCHITECTURE.md,
//! "Conversations": a request that died with its peer goes to the peer's next life, and a plan
//! whose pool died is wound down). A peer is an iceoryx2 node, known by its name. Its process is
//! found by listing the domain's nodes, which reads every node's files (2 ms with a robot's dozen
//! nodes on this machine), so that is done only while the peer is not known to run. From then on a
//! pidfd (`pidfd_open(2)`) stands for that process: it turns readable when the process ends, and a
//! later process given the same id is not it. The pidfds sit in an epoll set of their own, and
//! that set's one descriptor is what the service attaches to its WaitSet ([`PeerWatch`] is a
//! WaitSet attachment): a death wakes the service at once, and between deaths nothing is read.

use std::cell::RefCell;
use std::os::fd::{AsRawFd, OwnedFd};

use anyhow::{Context, anyhow};
use iceoryx2::node::Node;
use iceoryx2::prelude::CallbackProgression;
use iceoryx2_bb_posix::file_descriptor::{FileDescriptor, FileDescriptorBased};
use iceoryx2_bb_posix::file_descriptor_set::SynchronousMultiplexing;
use rustix::event::{Timespec, epoll};
use rustix::process::{Pid, PidfdFlags, pidfd_open};

use crate::channel::Ipc;

/// Watches several peers' nodes and reports each death once. Attach it to the WaitSet
/// (`attach_notification(&watch)`) and call [`PeerWatch::dead`] when it wakes the process, and
/// now and then besides (a peer that was down is looked for again only then).
#[derive(Debug)]
pub struct PeerWatch {
    peers: RefCell<Vec<Peer>>,
    /// The epoll set of the known holders' pidfds, each under its peer's index: readable while
    /// one of those processes has ended and [`PeerWatch::dead`] has not seen it yet.
    set: OwnedFd,
    /// `set` as the WaitSet takes it (not owning: `set` closes it).
    view: FileDescriptor,
}

#[derive(Debug)]
struct Peer {
    name: String,
    /// Its node's process, while it is known to run: a pidfd, in the set. Dropping it closes it,
    /// which takes it out of the set.
    holder: Option<OwnedFd>,
    /// Alive at the last look.
    was: bool,
}

impl PeerWatch {
    pub fn new<S: AsRef<str>>(nodes: &[S]) -> anyhow::Result<Self> {
        let set =
            epoll::create(epoll::CreateFlags::CLOEXEC).context("creating the peers' epoll set")?;
        let view = FileDescriptor::non_owning_new(set.as_raw_fd())
            .ok_or_else(|| anyhow!("the peers' epoll set is no open descriptor"))?;
        Ok(Self {
            peers: RefCell::new(
                nodes
                    .iter()
                    .map(|n| Peer {
                        name: n.as_ref().to_string(),
                        holder: None,
                        was: false,
                    })
                    .collect(),
            ),
            set,
            view,
        })
    }

    /// The peers whose node has died since the last look, in the order they were given. A peer
    /// whose process ended is reported even when its next life already runs (that one is watched
    /// from now on). Known holders cost one look at the set between them; a peer not known to run
    /// is looked for in the domain's node list.
    pub fn dead(&self, config: &iceoryx2::config::Config) -> anyhow::Result<Vec<String>> {
        let mut peers = self.peers.borrow_mut();
        let mut events = Vec::with_capacity(peers.len());
        let now = Timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        epoll::wait(
            &self.set,
            rustix::buffer::spare_capacity(&mut events),
            Some(&now),
        )
        .context("looking at the peers' processes")?;
        let ended: Vec<usize> = events
            .iter()
            .filter_map(|e| usize::try_from(e.data.u64()).ok())
            .collect();
        let mut out = Vec::new();
        for (i, p) in peers.iter_mut().enumerate() {
            let ended_now = ended.contains(&i);
            if ended_now {
                p.holder = None;
            }
            let alive = p.holder.is_some() || self.look_up(config, i, p)?;
            // A death is reported even when the next life runs already (found just now).
            if p.was && (ended_now || !alive) {
                out.push(p.name.clone());
            }
            p.was = alive;
        }
        Ok(out)
    }

    /// Finds peer `i`'s node in the domain; when it lives, its process becomes the holder.
    fn look_up(
        &self,
        config: &iceoryx2::config::Config,
        i: usize,
        p: &mut Peer,
    ) -> anyhow::Result<bool> {
        let Some(pid) = alive_node_process(config, &p.name)? else {
            return Ok(false);
        };
        // The node lives. Its process may end before it is opened (then the next look lists the
        // nodes again), and a kernel without pidfds (before 5.3) leaves it unwatched: listed at
        // every look, as a peer that is down is.
        match Pid::from_raw(pid).map(|pid| pidfd_open(pid, PidfdFlags::empty())) {
            Some(Ok(fd)) => {
                epoll::add(
                    &self.set,
                    &fd,
                    epoll::EventData::new_u64(i as u64),
                    epoll::EventFlags::IN,
                )
                .context("adding a peer to the epoll set")?;
                p.holder = Some(fd);
            }
            Some(Err(e)) => tracing::debug!("{}: no pidfd for process {pid}: {e}", p.name),
            None => {}
        }
        Ok(true)
    }
}

impl FileDescriptorBased for PeerWatch {
    fn file_descriptor(&self) -> &FileDescriptor {
        &self.view
    }
}

impl SynchronousMultiplexing for PeerWatch {}

/// The process holding a live node named `name` in the domain of `config`, if one does.
fn alive_node_process(
    config: &iceoryx2::config::Config,
    name: &str,
) -> anyhow::Result<Option<i32>> {
    use iceoryx2::node::{NodeState, NodeView};
    let mut pid = None;
    Node::<Ipc>::list(config, |state| {
        if let NodeState::Alive(view) = state
            && let Some(d) = view.details().as_ref()
            && d.name().as_str() == name
        {
            pid = Some(d.process_id().value());
            return CallbackProgression::Stop;
        }
        CallbackProgression::Continue
    })
    .map_err(|e| anyhow!("listing nodes: {e:?}"))?;
    Ok(pid)
}

#[cfg(test)]
mod tests {
    use std::io::{BufRead, BufReader, Read};
    use std::process::{Child, Command, Stdio};
    use std::time::{Duration, Instant};

    use iceoryx2::prelude::*;

    use super::PeerWatch;
    use crate::domain::OwnedDomain;

    /// What the child below is to do: `prefix|root|node name`.
    const CHILD: &str = "AP_PEER_WATCH_CHILD";

    /// Not a test of its own: the process a test below starts as a peer. It holds a node until its
    /// standard input closes (or it is killed).
    #[test]
    #[ignore = "run by the peer watch's test as its peer process"]
    fn a_peer_holding_a_node() {
        let Ok(what) = std::env::var(CHILD) else {
            return;
        };
        let mut parts = what.splitn(3, '|');
        let (Some(prefix), Some(root), Some(name)) = (parts.next(), parts.next(), parts.next())
        else {
            panic!("{CHILD}={what}: not prefix|root|name");
        };
        let config = crate::domain::config(prefix, std::path::Path::new(root)).expect("config");
        let _node = NodeBuilder::new()
            .name(&NodeName::new(name).expect("node name"))
            .config(&config)
            .create::<crate::channel::Ipc>()
            .expect("node");
        // On the line libtest began with the test's name.
        println!("peer-ready");
        let mut rest = Vec::new();
        let _ = std::io::stdin().read_to_end(&mut rest);
    }

    fn peer(d: &OwnedDomain, name: &str) -> Child {
        let mut child = Command::new(std::env::current_exe().expect("test binary"))
            .args([
                "--exact",
                "peers::tests::a_peer_holding_a_node",
                "--ignored",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(CHILD, format!("{}|{}|{name}", d.prefix, d.root.display()))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("the peer process");
        let out = child.stdout.take().expect("its stdout");
        let ready = BufReader::new(out)
            .lines()
            .any(|l| l.is_ok_and(|l| l.ends_with("peer-ready")));
        assert!(ready, "the peer made its node");
        child
    }

    /// Waits in a WaitSet that holds only the watch; whether it woke before `limit`.
    fn woken_by(watch: &PeerWatch, limit: Duration) -> bool {
        let waitset = WaitSetBuilder::new()
            .create::<crate::channel::Ipc>()
            .expect("waitset");
        let guard = waitset.attach_notification(watch).expect("attached");
        let mut woke = false;
        let started = Instant::now();
        while !woke && started.elapsed() < limit {
            waitset
                .wait_and_process_once_with_timeout(
                    |id| {
                        woke |= id.has_event_from(&guard);
                        CallbackProgression::Continue
                    },
                    limit.saturating_sub(started.elapsed()),
                )
                .expect("wait");
        }
        woke
    }

    /// A peer killed with SIGKILL wakes the watcher's WaitSet and is reported dead once; its next
    /// life is watched in turn; a peer never started is never reported; nothing wakes it while
    /// all live.
    #[test]
    fn a_peers_death_wakes_the_waitset_and_is_reported_once_per_life() {
        let root = tempfile::tempdir().expect("tmp");
        let d = OwnedDomain::unique("peerwatch", root.path()).expect("domain");
        let watch = PeerWatch::new(&["peer-a", "peer-b", "never-started"]).expect("watch");
        let mut a = peer(&d, "peer-a");
        let mut b = peer(&d, "peer-b");
        assert_eq!(watch.dead(&d.config).expect("look"), Vec::<String>::new());
        assert!(
            !woken_by(&watch, Duration::from_millis(200)),
            "nothing wakes the watcher while its peers live"
        );

        a.kill().expect("SIGKILL");
        assert!(
            woken_by(&watch, Duration::from_secs(10)),
            "the death woke the WaitSet"
        );
        assert_eq!(watch.dead(&d.config).expect("look"), vec!["peer-a"]);
        assert_eq!(
            watch.dead(&d.config).expect("look"),
            Vec::<String>::new(),
            "reported once"
        );
        let _ = a.wait();

        // Its next life: found at the next look, and its death reported in turn.
        let mut a2 = peer(&d, "peer-a");
        assert_eq!(watch.dead(&d.config).expect("look"), Vec::<String>::new());
        a2.kill().expect("SIGKILL");
        b.kill().expect("SIGKILL");
        let _ = (a2.wait(), b.wait());
        assert!(woken_by(&watch, Duration::from_secs(10)));
        assert_eq!(
            watch.dead(&d.config).expect("look"),
            vec!["peer-a", "peer-b"]
        );
    }
}
