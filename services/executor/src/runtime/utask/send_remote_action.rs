//! The `send_remote_action` uTask: send an Action to another pool and wait as the mode says
//! (§5.6.1).

use super::*;

pub(crate) const KIND: UTaskKind = UTaskKind {
    spec: UTaskSpec {
        name: "send_remote_action",
        resource: "any",
        description: "send an Action to another pool and wait as the mode says (§5.6.1)",
        params: &[
            P::required("pool", T::String, "the remote pool"),
            P::required("filename", T::String, "the Action file"),
            P::optional(
                "mode",
                T::String,
                "unmonitored (go on at once), monitored or mutual (both: wait, this Resource held by the aPlan, until it ran); absent: monitored; an Action's own <Remote> is §5.6.1's mutual Action",
            ),
            P::optional("object", T::Integer, "object the remote Action reserves at"),
            P::optional(
                "location",
                T::String,
                "\"a, b, c\": where the remote Action reserves (a pose or pan, tilt, zoom)",
            ),
            P::optional(
                "params",
                T::String,
                "\"name=value; …\": values overriding the remote Action's parameters",
            ),
        ],
        returns: &[P::optional("action", T::Integer, "id of the remote Action")],
    },
    begin,
};

fn begin(x: &mut Executor, call: &Call, now: f64, out: &mut Vec<Output>) -> Begun {
    let p = &call.params;
    let pool = p
        .get("pool")
        .map(|s| s.trim().to_string())
        .unwrap_or_default();
    match &x.pools {
        Some(pools) if !pools.contains(&pool) => {
            return Err(bad(format!(
                "`{pool}` is no pool of this robot ({})",
                pools.join(", ")
            )));
        }
        None if ipc_types::Resource::parse(&pool).is_none() => {
            return Err(bad(format!("`{pool}` is no pool name")));
        }
        _ => {}
    }
    if x.own_pool.as_deref() == Some(pool.as_str()) {
        return Err(bad(format!(
            "a remote Action goes to another pool, not this one (`{pool}`)"
        )));
    }
    let file = p.get("filename").cloned().unwrap_or_default();
    if file.trim().is_empty() {
        return Err(bad("missing parameter `filename`".into()));
    }
    let monitored = match p.get("mode").map(|m| m.trim()).unwrap_or("monitored") {
        "" | "monitored" | "mutual" => true,
        "unmonitored" => false,
        other => {
            return Err(bad(format!(
                "mode `{other}` is none of unmonitored, monitored, mutual"
            )));
        }
    };
    let target = object_or_actions(x, p, "object")?.unwrap_or(0);
    let location = match p.get("location").map(|l| l.trim()) {
        None | Some("") => None,
        Some(l) => Some(triple(l).map_err(bad)?),
    };
    let params = match p.get("params") {
        Some(list) => pairs(list).map_err(bad)?,
        None => Vec::new(),
    };
    let id = x.command_id();
    x.request(
        Output::AddRemote {
            id,
            attempt: 0,
            pool: pool.clone(),
            file,
            object: target,
            location,
            params,
        },
        now,
        out,
    );
    Ok(Some(Active::Remote {
        id,
        pool,
        monitored,
        action: None,
        task: 0,
        ran: false,
        gone: false,
    }))
}
