//! Other robots' pools (`mary/base`, docs/bridge.md), as a pool or the event-listener writes to
//! them: through the command and reply channels this host's bridge mirrors from the other robot.
//! They are opened when a command first goes to them (the bridge makes a mirror only once the
//! other host offers it); a command to one that is not there yet is held until the end of the
//! wake-up, then dropped with one warning, for the sender's own deadlines to send again. Their
//! replies are read at every wake-up, not on their notifications: across hosts a sample and its
//! notification arrive in no set order, and every sender wakes at least at its tick.

use std::collections::{HashMap, HashSet};

use iceoryx2::node::Node;
use ipc_types::pool::{PoolCommand, PoolReply};
use ipc_types::resources::PoolAddress;
use ipc_types::services::ServiceNames;

use crate::channel::{Ipc, Receiver, Sender};

struct Opened {
    commands: Sender<PoolCommand>,
    replies: Receiver<PoolReply>,
}

/// The other robots' pools one process writes to, by name (`mary/base`).
#[derive(Default)]
pub struct RemotePools {
    opened: HashMap<String, Opened>,
    /// Commands to pools not opened yet, for [`RemotePools::open_held`].
    held: Vec<(String, PoolCommand)>,
    /// Pools said to be missing (said once until they are there).
    missing: HashSet<String>,
}

impl std::fmt::Debug for RemotePools {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RemotePools")
            .field("opened", &self.opened.keys().collect::<Vec<_>>())
            .field("held", &self.held.len())
            .finish()
    }
}

impl RemotePools {
    /// Sends `cmd` to the pool `pool` (`robot/resource`), or holds it until its channels are
    /// opened.
    pub fn send(&mut self, pool: &str, cmd: PoolCommand) -> anyhow::Result<()> {
        match self.opened.get(pool) {
            Some(o) => {
                o.commands.send(cmd)?;
            }
            None => self.held.push((pool.to_string(), cmd)),
        }
        Ok(())
    }

    /// Opens the pools held commands wait for, with `node`, and sends those; a pool whose
    /// channels no bridge here mirrors is said once, and its commands are dropped.
    pub fn open_held(&mut self, node: &Node<Ipc>) -> anyhow::Result<()> {
        for (pool, cmd) in std::mem::take(&mut self.held) {
            if !self.opened.contains_key(&pool) {
                let Some(at) = PoolAddress::parse(&pool, "").filter(|a| a.robot.is_some()) else {
                    tracing::warn!("`{pool}` is no other robot's pool: dropped");
                    continue;
                };
                let robot = at.robot.unwrap_or_default();
                let names = ServiceNames::new(robot)?;
                let opened =
                    Sender::open(node, &names.pool_command(at.resource)).and_then(|commands| {
                        Ok(Opened {
                            commands,
                            replies: Receiver::open(node, &names.pool_reply(at.resource))?,
                        })
                    });
                match opened {
                    Ok(o) => {
                        tracing::info!(
                            "robot `{robot}`'s pool `{pool}` is reached through the bridge"
                        );
                        self.missing.remove(&pool);
                        self.opened.insert(pool.clone(), o);
                    }
                    Err(e) => {
                        if self.missing.insert(pool.clone()) {
                            tracing::warn!(
                                "robot `{robot}`'s pool `{pool}` is not reachable: its channels are not mirrored here (yet) by a bridge ({e}); sent again at the next deadline"
                            );
                        }
                        continue;
                    }
                }
            }
            self.send(&pool, cmd)?;
        }
        Ok(())
    }

    /// Every reply of the opened pools since the last call, with the pool's name.
    pub fn replies(&self, mut f: impl FnMut(&str, &PoolReply)) -> anyhow::Result<()> {
        for (pool, o) in &self.opened {
            o.replies.drain(|r| f(pool, r))?;
        }
        Ok(())
    }
}
