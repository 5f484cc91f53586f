//! The event-listener's payloads and its core ([`crate::host::ElHost`], [`crate::orders`]): the
//! pools' EL commands and the world model's snapshots in; replies, EL events, the listing and
//! the ELs' responses as pool commands out. A response for a pool the robot does not have, or a
//! `Sync` whose set does not decode, is refused with a reason: a pool writes the set, but any
//! process of the domain can write any bytes there.

use ipc_types::el::{ElCommandHeader, ElEvent, ElEventKind, ElReply};
use ipc_types::listing::{ElListing, ElRow, WantedEls};
use ipc_types::pool::{
    ERROR_RECOVERABLE, ERROR_SERIOUS, PoolCommand, PoolCommandKind, RemoteOrigin,
};
use ipc_types::resources::PoolAddress;
use ipc_types::world::{ROBOT, WmObject};
use ipc_types::{Message, Name, ReplyStatus, Resource, Stamp};
use tasks::model::{ErrorSeverity, ResponseCommand};

use crate::host::{ElHost, ElKey, Obj, PoolOrder, World};

/// The world model's snapshot as ELs see it.
pub fn world(objects: &[WmObject]) -> World {
    let robot = (objects.iter())
        .find(|o| o.id == ROBOT)
        .map_or((0.0, 0.0), |r| (r.place[0], r.place[1]));
    World {
        robot,
        objects: (objects.iter())
            .map(|o| Obj {
                id: o.id,
                kind: o.kind.as_str().to_string(),
                x: o.place[0],
                y: o.place[1],
                speed: o.speed[0].hypot(o.speed[1]),
                existence: o.existence,
                located: 1.0 - o.uniform_weight(),
            })
            .collect(),
    }
}

/// The EL an EL command is about.
pub fn key(h: &ElCommandHeader) -> ElKey {
    ElKey {
        pool: h.pool,
        task: h.task_id,
        action: h.action_id,
        el_id: h.el_id,
    }
}

/// The answer to command `id` of `pool`.
pub fn reply(life: u64, pool: Resource, id: u64, status: ReplyStatus, message: &str) -> ElReply {
    ElReply {
        life,
        pool,
        id,
        status: status.into(),
        message: Message::new(message),
    }
}

/// What an EL did, for onlookers (the recorder, the monitor): `kind` is its EL kind's name.
pub fn event(
    life: u64,
    stamp: Stamp,
    key: ElKey,
    kind: &str,
    event: ElEventKind,
    object: Option<u64>,
    message: &str,
) -> ElEvent {
    ElEvent {
        life,
        stamp,
        pool: key.pool,
        task_id: key.task,
        action_id: key.action,
        el_id: key.el_id,
        kind_name: Name::new(kind),
        event: event.into(),
        object: object.unwrap_or(0),
        message: Message::new(message),
    }
}

/// Why a response is not sent.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refused {
    #[error("response for unknown pool `{0}`")]
    UnknownPool(String),
    #[error("the set of wanted ELs does not decode: {0}")]
    Sync(String),
}

/// An EL's response on robot `robot` as the pool command it is, for the pool it names (`ptu`, or
/// `mary/ptu` on another robot); `None` for the responses the event-listener carries out itself
/// (add or remove an EL). A Task id means something only in the pool that holds the Task: an
/// Action added to another pool names its EL's Task as its origin instead, whose pauses it
/// follows (§5.7.2).
pub fn order(
    o: &PoolOrder,
    pools: &[Resource],
    robot: &str,
) -> Result<Option<(String, PoolCommand)>, Refused> {
    let at = (PoolAddress::parse(&o.pool, robot))
        .filter(|a| a.robot.is_some() || pools.contains(&a.resource))
        .ok_or_else(|| Refused::UnknownPool(o.pool.clone()))?;
    let pool = at.resource;
    let kind = match o.command {
        ResponseCommand::AddAction => PoolCommandKind::AddAction,
        ResponseCommand::RemoveAction => PoolCommandKind::RemoveAction,
        ResponseCommand::AddTask => PoolCommandKind::AddTask,
        ResponseCommand::RemoveTask => PoolCommandKind::RemoveTask,
        ResponseCommand::PauseTask => PoolCommandKind::PauseTask,
        ResponseCommand::RestartAction => PoolCommandKind::RestartAction,
        ResponseCommand::Error => PoolCommandKind::ActionError,
        ResponseCommand::AddEl | ResponseCommand::RemoveEl => return Ok(None),
    };
    let same_pool = at.robot.is_none() && o.owner == pool;
    let origin = match kind {
        PoolCommandKind::AddAction if !same_pool && o.task != 0 => RemoteOrigin {
            robot: Name::new(robot),
            pool: o.owner,
            task_id: o.task,
            action_id: o.action,
            ..Default::default()
        },
        _ => RemoteOrigin::default(),
    };
    let cmd = PoolCommand {
        kind: kind.into(),
        file: o.file.as_deref().unwrap_or("").into(),
        task_id: if same_pool { o.task } else { 0 },
        action_id: o.action,
        instances: 1,
        event_object: o.event_object.unwrap_or(0),
        origin,
        notice: match &o.error {
            Some((ErrorSeverity::Serious, _)) => ERROR_SERIOUS,
            Some((ErrorSeverity::Recoverable, _)) => ERROR_RECOVERABLE,
            None => 0,
        },
        message: Message::new(o.error.as_ref().map_or("", |e| e.1.as_str())),
        ..Default::default()
    };
    Ok(Some((at.name(), cmd)))
}

/// The set of ELs a pool's `Sync` sends.
pub fn wanted(body: &[u8]) -> Result<WantedEls, Refused> {
    ipc_types::codec::decode(body).map_err(|e| Refused::Sync(e.to_string()))
}

/// Every EL instance with its owners.
pub fn listing(host: &ElHost) -> ElListing {
    ElListing {
        els: (host.instances())
            .map(|i| ElRow {
                pool: i.pool.clone(),
                task: i.key.task,
                action: i.key.action,
                el_id: i.key.el_id,
                name: i.def.name.clone().unwrap_or_default(),
                kind: i.def.kind.clone(),
                threshold: i.def.threshold,
                object: i.object,
                file: i.file.clone(),
                fired: i.fired,
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The robot's pools in these tests: the thesis's two.
    const POOLS: [Resource; 2] = [Resource::named("base"), Resource::named("ptu")];

    fn order_to(pool: &str, command: ResponseCommand, owner: Resource) -> PoolOrder {
        PoolOrder {
            pool: pool.into(),
            command,
            file: Some("TrackHuman.xml".into()),
            task: 4,
            action: 9,
            owner,
            event_object: Some(42),
            error: None,
        }
    }

    #[test]
    fn an_action_for_the_els_own_pool_joins_its_task_and_for_another_pool_names_it_as_origin() {
        let own = order_to("ptu", ResponseCommand::AddAction, Resource::named("ptu"));
        let (pool, cmd) = order(&own, &POOLS, "rolloottori")
            .expect("known pool")
            .expect("a pool command");
        assert_eq!(
            (pool.as_str(), cmd.task_id, cmd.origin.task_id),
            ("ptu", 4, 0)
        );
        assert_eq!(
            (cmd.event_object, cmd.file.as_str()),
            (42, "TrackHuman.xml")
        );
        let other = order_to("base", ResponseCommand::AddAction, Resource::named("ptu"));
        let (pool, cmd) = order(&other, &POOLS, "rolloottori")
            .expect("known pool")
            .expect("a pool command");
        assert_eq!((pool.as_str(), cmd.task_id), ("base", 0));
        assert_eq!(
            (cmd.origin.pool, cmd.origin.task_id),
            (Resource::named("ptu"), 4)
        );
    }

    #[test]
    fn a_response_for_an_unknown_pool_or_a_sync_that_does_not_decode_is_refused() {
        let unknown = order_to("arm", ResponseCommand::AddAction, Resource::named("ptu"));
        assert_eq!(
            order(&unknown, &POOLS, "rolloottori"),
            Err(Refused::UnknownPool("arm".into()))
        );
        let el = order_to("ptu", ResponseCommand::AddEl, Resource::named("ptu"));
        assert_eq!(
            order(&el, &POOLS, "rolloottori"),
            Ok(None),
            "carried out by the event-listener itself"
        );
        assert!(matches!(wanted(&[0xff; 3]), Err(Refused::Sync(_))));
        let mut error = order_to("ptu", ResponseCommand::Error, Resource::named("ptu"));
        error.error = Some((ErrorSeverity::Serious, "blocked".into()));
        let (_, cmd) = order(&error, &POOLS, "rolloottori")
            .expect("known")
            .expect("a command");
        assert_eq!(
            (cmd.notice, cmd.message.as_str()),
            (ERROR_SERIOUS, "blocked")
        );
    }

    /// §5.7.2 across robots: an Action an EL adds to MARY's pool names the EL's Task, with this
    /// robot, as its origin; MARY's own name reads as this robot's pool.
    #[test]
    fn an_action_for_another_robots_pool_names_this_robots_task_as_origin() {
        let other = order_to(
            "mary/ptu",
            ResponseCommand::AddAction,
            Resource::named("base"),
        );
        let (pool, cmd) = order(&other, &POOLS, "rolloottori")
            .expect("another robot's pool")
            .expect("a pool command");
        assert_eq!((pool.as_str(), cmd.task_id), ("mary/ptu", 0));
        assert_eq!(
            (
                cmd.origin.robot.as_str(),
                cmd.origin.pool.as_str(),
                cmd.origin.task_id
            ),
            ("rolloottori", "base", 4)
        );
        let own = order_to(
            "rolloottori/ptu",
            ResponseCommand::AddAction,
            Resource::named("ptu"),
        );
        let (pool, cmd) = order(&own, &POOLS, "rolloottori")
            .expect("own")
            .expect("a command");
        assert_eq!((pool.as_str(), cmd.task_id), ("ptu", 4));
        let bad = order_to(
            "mary/Ptu",
            ResponseCommand::AddAction,
            Resource::named("ptu"),
        );
        assert!(order(&bad, &POOLS, "rolloottori").is_err());
    }
}
