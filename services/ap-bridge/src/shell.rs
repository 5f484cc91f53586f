//! The bridge process: iceoryx2's link between this domain and Zenoh, woken by the link's own
//! listener (what comes from other hosts, offers changing), by this domain's channels it carries
//! (what goes out), and by a slow discovery tick (services made or gone here).

use std::cell::OnceCell;
use std::collections::BTreeSet;
use std::rc::Rc;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::*;
use iceoryx2::service::static_config::messaging_pattern::MessagingPattern as Pattern;
use iceoryx2_integrations_zenoh_link_carrier::ZenohCarrier;
use iceoryx2_link::Link;
use iceoryx2_link_tunnel::Tunnel;
use ipc_types::bridge::BridgeStatus;
use runtime::channel::{Ipc, Sender};
use runtime::service::{Context, Next, Source, Woke};
use zenoh::Wait;

use crate::config::{BridgeArgs, Crossing, Scope};

/// How often the bridge looks for services made or removed in its own domain (the link has no
/// wake-up for those). A round lists every service of the domain with the nodes that hold it:
/// about 1,800 files opened on a launched robot, a fifth of a core at two rounds a second, so
/// rounds are slow, and run at once when a host joins or leaves.
pub const DISCOVERY: Duration = Duration::from_secs(5);

/// Rounds while an operator's bridge waits for its robot's services to come in.
pub const FIRST_ROUNDS: Duration = Duration::from_millis(300);

/// Mirrors of other hosts' services whose notifications the bridge can wait on at once.
pub const MIRROR_SLOTS: usize = 96;

type Backend = Tunnel<ZenohCarrier>;

/// What wakes the bridge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Key {
    /// The link: a frame or an offer from another host.
    Link,
    /// A channel of this domain that the link carries: something to send.
    Local,
    /// The discovery tick.
    Discover,
}

/// The ports the WaitSet borrows.
#[derive(Debug)]
pub struct Inputs {
    wake: Listener<iceoryx2_link_backend::WakeService>,
    /// This robot's exported and accepted channels (known when the bridge starts).
    own: Vec<Listener<Ipc>>,
    /// Mirrors of other hosts' channels, filled as the link makes them.
    mirrors: Vec<OnceCell<Listener<Ipc>>>,
}

/// The bridge's state.
pub struct Bridge {
    link: Link<Ipc, Backend>,
    /// The Zenoh session the link's carrier runs on (asked how many peers it has).
    session: zenoh::Session,
    /// Peers connected at the last discovery round: with none, nothing here is worth waking for.
    peers: usize,
    scope: Rc<Scope>,
    status: Option<Sender<BridgeStatus>>,
    counts: BridgeStatus,
    /// Mirrors with a wake-up slot, by name.
    watched: BTreeSet<String>,
    /// Services of another protocol version, each logged once.
    refused: BTreeSet<String>,
    /// On an operator's machine: print `ready` once the robot's services are mirrored.
    announce_ready: bool,
    mirrored_before: usize,
}

impl std::fmt::Debug for Bridge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bridge")
            .field("counts", &self.counts)
            .finish()
    }
}

/// How a bridge is started: in a robot's graph (its services exported) or on an operator's
/// machine (one robot's services mirrored into a domain of its own).
#[derive(Debug, Clone)]
pub struct Plan {
    pub args: BridgeArgs,
    /// Which services cross, by name.
    pub scope: Scope,
    /// This robot's services with how each crosses (empty on an operator's machine).
    pub own: Vec<(String, Crossing)>,
    pub operator: bool,
    /// The Zenoh session's configuration.
    pub zenoh: zenoh::Config,
}

impl Plan {
    /// The plan for robot `robot`'s bridge with `resources` (or an operator's, importing
    /// `robot`), checked before anything of the robot is touched: patterns, and authentication
    /// wherever commands are accepted.
    pub fn new(
        args: BridgeArgs,
        robot: &str,
        resources: &[ipc_types::Resource],
        operator: bool,
    ) -> anyhow::Result<Self> {
        let mut args = args;
        if operator {
            if !args.accept.is_empty() {
                anyhow::bail!("an operator's bridge accepts no commands (--accept)");
            }
            args.import = vec![robot.to_string()];
        }
        let names = ipc_types::services::ServiceNames::new(robot)?;
        let scope = Scope::new((!operator).then_some(robot), &args)?;
        let own = match operator {
            true => Vec::new(),
            false => own_services(&names, resources, &scope),
        };
        let zenoh = crate::config::zenoh_config(&args, &read_only_keys(&own)?, operator)?;
        if scope.accepts_commands() && !crate::config::authenticates(&zenoh) {
            anyhow::bail!(
                "accepting commands from other hosts ({}) needs a Zenoh configuration that authenticates every peer: TLS with client certificates (transport.link.tls.enable_mtls) or user and password (transport.auth.usrpwd.dictionary_file), given with --zenoh-config (docs/bridge.md)",
                args.accept.join(", ")
            );
        }
        Ok(Self {
            args,
            scope,
            own,
            operator,
            zenoh,
        })
    }
}

impl Bridge {
    pub fn open(plan: &Plan, cx: &Context) -> anyhow::Result<(Self, Inputs)> {
        let scope = Rc::new(plan.scope.clone());
        let session = zenoh::open(plan.zenoh.clone())
            .wait()
            .map_err(|e| anyhow::anyhow!("opening the Zenoh session: {e}"))?;
        let carrier = ZenohCarrier::open(session.clone())
            .map_err(|e| anyhow::anyhow!("the link's carrier on the Zenoh session: {e}"))?;
        // Mirrors are made with this domain's defaults: give them what our state topics have
        // (a late reader gets the latest sample) and room for several readers and writers.
        let mut mirror_config = cx.config().clone();
        let ps = &mut mirror_config.defaults.publish_subscribe;
        ps.publisher_history_size = 1;
        ps.subscriber_max_buffer_size = 32;
        ps.max_subscribers = 8;
        ps.max_publishers = 8;
        ps.enable_safe_overflow = true;
        let ev = &mut mirror_config.defaults.event;
        ev.max_listeners = 8;
        ev.max_notifiers = 8;
        let tunnel = Tunnel::new(carrier, &mirror_config);
        let node = cx.another_node("ap-bridge-link")?;
        let filter = scope.clone();
        let mut link =
            Link::new(node, tunnel).with_filter(move |name| filter.admits(name.as_str()));
        if tracing::enabled!(tracing::Level::TRACE) {
            // What every bridge moved at each propagation, in the log (`RUST_LOG=trace`).
            link = link.with_monitoring();
        }
        let wake = link
            .listener()
            .map_err(|e| anyhow::anyhow!("the link's listener: {e}"))?;
        let mut own = Vec::new();
        for (name, _) in &plan.own {
            own.push(runtime::channel::open_listener(cx.node(), name)?);
        }
        let status = match plan.operator {
            true => None,
            false => Some(Sender::open(cx.node(), &cx.names().bridge_status())?),
        };
        let counts = BridgeStatus {
            life: cx.life().get(),
            protocol_version: ipc_types::PROTOCOL_VERSION,
            exported: count(&plan.own, Crossing::Exported),
            accepted: count(&plan.own, Crossing::Accepted),
            ..BridgeStatus::default()
        };
        let inputs = Inputs {
            wake,
            own,
            mirrors: (0..MIRROR_SLOTS).map(|_| OnceCell::new()).collect(),
        };
        let bridge = Self {
            link,
            session,
            peers: 0,
            scope,
            status,
            counts,
            watched: BTreeSet::new(),
            refused: BTreeSet::new(),
            announce_ready: plan.operator,
            mirrored_before: 0,
        };
        Ok((bridge, inputs))
    }

    /// One discovery round: the link's, then the mirrors looked over (wake-up slots, versions).
    fn discover(&mut self, p: &Inputs, cx: &Context) -> anyhow::Result<()> {
        self.counts.discoveries += 1;
        self.peers = self.session.info().peers_zid().wait().count();
        if let Err(e) = self.link.discover() {
            self.counts.errors += 1;
            tracing::warn!("discovery: {e}");
        }
        let imports = self.scope.imports().to_vec();
        if imports.is_empty() {
            // Nothing mirrored here: the link's own listing was the only one needed.
            return Ok(());
        }
        let mut mirrors = Vec::new();
        let listed = <Ipc as iceoryx2::service::Service>::list(cx.config(), |details| {
            let name = details.static_details.name().as_str().to_string();
            if imports.iter().any(|i| name.starts_with(i.as_str())) {
                let pattern = details.static_details.messaging_pattern();
                let foreign = match pattern {
                    Pattern::PublishSubscribe(_) => {
                        let t = details
                            .static_details
                            .publish_subscribe()
                            .message_type_details();
                        [&t.payload, &t.user_header]
                            .iter()
                            .map(|d| d.type_name().to_string())
                            .find(|n| is_foreign_version(n))
                    }
                    _ => None,
                };
                let is_event = matches!(pattern, Pattern::Event(_));
                mirrors.push((name, is_event, foreign));
            }
            CallbackProgression::Continue
        });
        if let Err(e) = listed {
            self.counts.errors += 1;
            tracing::warn!("listing this domain's services: {e:?}");
        }
        let mut imported = BTreeSet::new();
        for (name, is_event, foreign) in mirrors {
            if let Some(type_name) = foreign {
                if self.refused.insert(name.clone()) {
                    tracing::warn!(
                        "refused `{name}`: another host offers it as `{type_name}`, not protocol version {} (every process here refuses to open it)",
                        ipc_types::PROTOCOL_VERSION
                    );
                }
                continue;
            }
            imported.insert(name.clone());
            if is_event && !self.watched.contains(&name) {
                self.watch(p, cx, &name);
            }
        }
        self.counts.imported = imported.len() as u32;
        self.counts.refused_version = self.refused.len() as u32;
        if self.announce_ready && !imported.is_empty() && imported.len() == self.mirrored_before {
            // The robot's offers came in one burst; a round that added none means they are in.
            println!("ready {}", imported.len());
            self.announce_ready = false;
        }
        self.mirrored_before = imported.len();
        Ok(())
    }

    /// Waits on the mirror `name`'s notifications from now on (what a process here sends on it
    /// goes out at once).
    fn watch(&mut self, p: &Inputs, cx: &Context, name: &str) {
        let Some(slot) = p.mirrors.iter().find(|c| c.get().is_none()) else {
            return;
        };
        match runtime::channel::open_listener(cx.node(), name) {
            Ok(l) => {
                let _ = slot.set(l);
                self.watched.insert(name.to_string());
            }
            Err(e) => tracing::debug!("not yet watching `{name}`: {e}"),
        }
    }

    fn publish(&mut self) -> anyhow::Result<()> {
        if let Some(s) = &self.status {
            s.send(self.counts)?;
        }
        Ok(())
    }
}

fn count(own: &[(String, Crossing)], c: Crossing) -> u32 {
    own.iter().filter(|(_, x)| *x == c).count() as u32
}

/// A type name of our wire from another protocol version.
pub fn is_foreign_version(type_name: &str) -> bool {
    type_name.starts_with("ipc_types::") && !type_name.contains(&ipc_types::version_segment())
}

/// The Zenoh keys of every exported (read-only) service of this robot.
fn read_only_keys(own: &[(String, Crossing)]) -> anyhow::Result<Vec<String>> {
    let mut keys = Vec::new();
    for (name, c) in own {
        if *c == Crossing::Exported {
            keys.extend(crate::config::channel_keys(name)?);
        }
    }
    Ok(keys)
}

impl runtime::service::Service for Bridge {
    type Key = Key;
    type Inputs = Inputs;

    fn sources<'a>(&self, p: &'a Inputs) -> Vec<(Key, Source<'a>)> {
        let mut s = vec![(Key::Link, Source::Fd(&p.wake))];
        s.extend(
            p.own
                .iter()
                .map(|l| (Key::Local, Source::NotifiedWhileWanted(l))),
        );
        s.extend(p.mirrors.iter().map(|c| (Key::Local, Source::Later(c))));
        s.push((Key::Discover, Source::Every(DISCOVERY)));
        s
    }

    fn wake(&mut self, p: &Inputs, woke: &Woke<'_, Key>, cx: &Context) -> anyhow::Result<Next> {
        // Take every pending wake-up first: what they announce is moved below.
        let _ = p.wake.try_wait(|_| {});
        for l in p.own.iter().chain(p.mirrors.iter().filter_map(|c| c.get())) {
            let _ = l.try_wait(|_| {});
        }
        // A host that joins or leaves wakes the link: look at once rather than at the next tick.
        let peers_changed =
            woke.by(Key::Link) && self.session.info().peers_zid().wait().count() != self.peers;
        // An operator's bridge looks often until its robot's services are in.
        let waiting = self.announce_ready && woke.fired().is_empty();
        if woke.first() || woke.by(Key::Discover) || peers_changed || waiting {
            self.discover(p, cx)?;
            self.publish()?;
        }
        let next = match self.announce_ready {
            true => Next::WaitAtMost(FIRST_ROUNDS),
            false => Next::Wait,
        };
        self.counts.wakes += 1;
        if let Err(e) = self.link.propagate() {
            self.counts.errors += 1;
            tracing::warn!("propagation: {e}");
        }
        Ok(next)
    }
}

/// The services of this robot the bridge carries, from the robot's Resources.
pub fn own_services(
    names: &ipc_types::services::ServiceNames,
    resources: &[ipc_types::Resource],
    scope: &Scope,
) -> Vec<(String, Crossing)> {
    names
        .all(resources)
        .into_iter()
        .map(|s| {
            let c = scope.crossing(&s.name);
            (s.name, c)
        })
        .filter(|(_, c)| *c != Crossing::Local)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_our_payloads_of_another_version_are_foreign() {
        let ours = std::any::type_name::<ipc_types::pool::PoolStatus>();
        assert!(!is_foreign_version(ours), "{ours}");
        assert!(is_foreign_version("ipc_types::v9::pool::PoolStatus"));
        assert!(is_foreign_version("ipc_types::pool::PoolStatus"));
        // Not ours at all (a slice's element, another program's type): not counted.
        assert!(!is_foreign_version("u8"));
        assert!(!is_foreign_version("other::v9::Thing"));
    }
}
