//! What the bridge carries and how it reaches other hosts: the robot configuration's `[bridge]`
//! table as the launcher passes it, the service names it admits, and the Zenoh configuration it
//! opens its session with (docs/bridge.md).
//!
//! Three kinds of service cross:
//! - **exported** services of this robot, read-only: status, listings, events. A peer can read
//!   them; what a peer writes on them is dropped by Zenoh's access control before it reaches the
//!   link (the rules are made here, from the services' iceoryx2 hashes);
//! - **accepted** command channels of this robot (and, for a `…/command`, its `…/reply`, read-only):
//!   only when the Zenoh configuration authenticates every peer (TLS with client certificates, or
//!   user and password), checked at start;
//! - **imported** services of the other robots named, mirrored into this robot's domain.

use std::path::PathBuf;

use anyhow::{Context as _, bail};
use iceoryx2::prelude::*;
use iceoryx2::service::messaging_pattern::MessagingPattern;
use iceoryx2::service::service_hash::ServiceHash;

/// The default exports: what `apctl pool status`, `monitor` and a recorder read.
/// Not the simulator's clock: it ticks at every simulation step (hundreds of times a second),
/// and each tick would wake the bridge; export it (`--export sim/clock`) for a remote recorder.
pub const READ_ONLY: &[&str] = &[
    "robot/presence",
    "robot/speech",
    "launch/status",
    "base/state",
    "ptu/state",
    "arm/state",
    "el/event",
    "el/listing",
    "world/change",
    "bridge/status",
    "*/pool/status",
    "*/pool/listing",
    "*/exec/status",
];

/// Where the bridge listens by default: loopback only.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:7447";

/// The bridge's settings, as `ap-bridge`'s arguments (the launcher makes them from `[bridge]`).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct BridgeArgs {
    /// Zenoh endpoints to listen on (repeatable), e.g. `tcp/0.0.0.0:7447` or `tls/host:7448`.
    /// Default: tcp/127.0.0.1:7447, loopback only. `none`: listen nowhere.
    #[arg(long)]
    pub listen: Vec<String>,
    /// Zenoh endpoints of other hosts' bridges to connect to (repeatable).
    #[arg(long)]
    pub connect: Vec<String>,
    /// Find peers by multicast scouting too (off by default: only the endpoints given).
    #[arg(long)]
    pub scouting: bool,
    /// This robot's services exported read-only, as patterns after `ap/<robot>/` (`*` within a
    /// name segment, `**` across them); repeatable. Default: status, listings and events.
    #[arg(long)]
    pub export: Vec<String>,
    /// This robot's command channels accepted from other hosts (patterns as `--export`); a
    /// `…/command` brings its `…/reply` along, read-only. Needs an authenticating
    /// `--zenoh-config`.
    #[arg(long)]
    pub accept: Vec<String>,
    /// Other robots whose exported services are mirrored here (repeatable).
    #[arg(long)]
    pub import: Vec<String>,
    /// A Zenoh configuration file (JSON5) for TLS and authentication; the endpoints, scouting
    /// and access control above are set over it.
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
}

/// One pattern over service names: `*` matches within a segment, `**` across segments.
fn matches(pattern: &str, name: &str) -> bool {
    fn go(p: &[&str], n: &[&str]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some(&"**"), _) => go(&p[1..], n) || (!n.is_empty() && go(p, &n[1..])),
            (Some(seg), Some(name)) => segment(seg, name) && go(&p[1..], &n[1..]),
            _ => false,
        }
    }
    fn segment(p: &str, n: &str) -> bool {
        match p.split_once('*') {
            None => p == n,
            Some((head, tail)) => {
                n.starts_with(head)
                    && (head.len()..=n.len())
                        .filter(|i| n.is_char_boundary(*i))
                        .any(|i| segment(tail, &n[i..]))
            }
        }
    }
    let p: Vec<&str> = pattern.split('/').collect();
    let n: Vec<&str> = name.split('/').collect();
    go(&p, &n)
}

/// How the bridge treats one service name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Crossing {
    /// This robot's, readable from other hosts.
    Exported,
    /// This robot's, writable from other hosts (authenticated).
    Accepted,
    /// Another robot's, mirrored here.
    Imported,
    /// Not bridged.
    Local,
}

/// Which services cross, decided by name alone (the link asks for every name it would bridge).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Scope {
    /// `ap/<robot>/`, or empty for an operator's bridge, which has no robot of its own.
    own: String,
    export: Vec<String>,
    accept: Vec<String>,
    imports: Vec<String>,
}

impl Scope {
    /// The scope of robot `robot`'s bridge (`None`: an operator's, importing only).
    pub fn new(robot: Option<&str>, args: &BridgeArgs) -> anyhow::Result<Self> {
        let mut export: Vec<String> = match args.export.is_empty() {
            true => READ_ONLY.iter().map(|s| s.to_string()).collect(),
            false => args.export.clone(),
        };
        for a in &args.accept {
            if let Some(head) = a.strip_suffix("command") {
                export.push(format!("{head}reply"));
            }
        }
        for p in export.iter().chain(&args.accept) {
            if p.is_empty() || p.starts_with('/') || p.starts_with("ap/") {
                bail!("service pattern `{p}`: write it after `ap/<robot>/` (e.g. `*/pool/status`)");
            }
        }
        for r in &args.import {
            ipc_types::services::ServiceNames::new(r).with_context(|| format!("--import `{r}`"))?;
        }
        Ok(Self {
            own: robot.map(|r| format!("ap/{r}/")).unwrap_or_default(),
            export,
            accept: args.accept.clone(),
            imports: args.import.iter().map(|r| format!("ap/{r}/")).collect(),
        })
    }

    /// How the service `name` crosses.
    pub fn crossing(&self, name: &str) -> Crossing {
        if !self.own.is_empty()
            && let Some(rest) = name.strip_prefix(&self.own)
        {
            if self.accept.iter().any(|p| matches(p, rest)) {
                return Crossing::Accepted;
            }
            if self.export.iter().any(|p| matches(p, rest)) {
                return Crossing::Exported;
            }
            return Crossing::Local;
        }
        match self.imports.iter().any(|i| name.starts_with(i.as_str())) {
            true => Crossing::Imported,
            false => Crossing::Local,
        }
    }

    /// Whether the link bridges `name`.
    pub fn admits(&self, name: &str) -> bool {
        self.crossing(name) != Crossing::Local
    }

    /// The robots whose services are mirrored here, as `ap/<robot>/`.
    pub fn imports(&self) -> &[String] {
        &self.imports
    }

    pub fn accepts_commands(&self) -> bool {
        !self.accept.is_empty()
    }
}

/// The Zenoh key expressions of a service's channels, both patterns (publish-subscribe and
/// event): the carrier keys a channel by the iceoryx2 service hash (`iox2/v1/channel/<hash>/
/// <fingerprint>`), so access control can name one service.
pub fn channel_keys(name: &str) -> anyhow::Result<[String; 2]> {
    type Hasher = <ipc::Service as iceoryx2::service::Service>::ServiceNameHasher;
    let sn = ServiceName::new(name).map_err(|e| anyhow::anyhow!("service name `{name}`: {e:?}"))?;
    let key = |p| {
        let hash = ServiceHash::new::<Hasher>(&sn, p);
        format!("iox2/v1/channel/{}/*", hash.as_str())
    };
    Ok([
        key(MessagingPattern::PublishSubscribe),
        key(MessagingPattern::Event),
    ])
}

/// Zenoh's error for a configuration file, as `FILE:LINE:COLUMN: what` when it names a place
/// (its parser's ` --> L:C` and `= what` lines), and without the Zenoh source location it
/// appends (` at …/lib.rs:N.`).
fn file_error(path: &std::path::Path, zenoh: &str) -> String {
    let zenoh = match zenoh.rfind(" at /") {
        Some(at) if zenoh.ends_with('.') => &zenoh[..at],
        _ => zenoh,
    };
    let place = zenoh
        .split_once("--> ")
        .and_then(|(_, rest)| rest.split_whitespace().next())
        .filter(|p| p.split(':').all(|n| n.parse::<u32>().is_ok()));
    let what = zenoh
        .lines()
        .find_map(|l| l.trim().strip_prefix("= "))
        .unwrap_or(zenoh.trim());
    match place {
        Some(place) => format!("{}:{place}: {what}", path.display()),
        None => format!("{}: {what}", path.display()),
    }
}

/// Whether a Zenoh configuration authenticates every peer: TLS with client certificates, or
/// user and password.
pub fn authenticates(config: &zenoh::Config) -> bool {
    let get = |k: &str| config.get_json(k).unwrap_or_default();
    let mtls = get("transport/link/tls/enable_mtls") == "true";
    let usrpwd = !matches!(
        get("transport/auth/usrpwd/dictionary_file").as_str(),
        "" | "null"
    );
    mtls || usrpwd
}

/// The Zenoh configuration of the bridge's session: the file's (if any), with the endpoints,
/// scouting and, for `read_only` channel keys, access control that drops what other hosts put on
/// them.
pub fn zenoh_config(
    args: &BridgeArgs,
    read_only: &[String],
    operator: bool,
) -> anyhow::Result<zenoh::Config> {
    let mut c = match &args.zenoh_config {
        Some(path) => zenoh::Config::from_file(path)
            .map_err(|e| anyhow::anyhow!("{}", file_error(path, &e.to_string())))?,
        None => zenoh::Config::default(),
    };
    let json = |v: &serde_json::Value| v.to_string();
    let listen: Vec<String> = match (args.listen.as_slice(), operator) {
        ([], false) => vec![DEFAULT_LISTEN.to_string()],
        ([], true) => Vec::new(),
        (l, _) => l.iter().filter(|e| *e != "none").cloned().collect(),
    };
    let set = |c: &mut zenoh::Config, key: &str, v: serde_json::Value| {
        c.insert_json5(key, &json(&v))
            .map_err(|e| anyhow::anyhow!("Zenoh configuration `{key}`: {e}"))
    };
    set(&mut c, "mode", serde_json::json!("peer"))?;
    set(&mut c, "listen/endpoints", serde_json::json!(listen))?;
    set(&mut c, "connect/endpoints", serde_json::json!(args.connect))?;
    set(
        &mut c,
        "scouting/multicast/enabled",
        serde_json::json!(args.scouting),
    )?;
    set(
        &mut c,
        "scouting/gossip/enabled",
        serde_json::json!(args.scouting),
    )?;
    if !read_only.is_empty() {
        let acl = serde_json::json!({
            "enabled": true,
            "default_permission": "allow",
            "rules": [{
                "id": "read-only",
                "messages": ["put"],
                "flows": ["ingress"],
                "permission": "deny",
                "key_exprs": read_only,
            }],
            "subjects": [{ "id": "every-peer" }],
            "policies": [{ "rules": ["read-only"], "subjects": ["every-peer"] }],
        });
        set(&mut c, "access_control", acl)?;
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(accept: &[&str], import: &[&str]) -> BridgeArgs {
        BridgeArgs {
            accept: accept.iter().map(|s| s.to_string()).collect(),
            import: import.iter().map(|s| s.to_string()).collect(),
            ..BridgeArgs::default()
        }
    }

    #[test]
    fn patterns_match_within_and_across_segments() {
        assert!(matches("*/pool/status", "base/pool/status"));
        assert!(!matches("*/pool/status", "base/pool/command"));
        assert!(!matches("*/status", "base/pool/status"));
        assert!(matches("**/status", "base/pool/status"));
        assert!(matches("sim/*", "sim/clock"));
        assert!(matches("p*l/x", "pool/x"));
        assert!(!matches("sim/clock", "sim/clocks"));
    }

    #[test]
    fn by_default_status_is_exported_and_commands_stay_home() {
        let s = Scope::new(Some("rolloottori"), &args(&[], &[])).expect("scope");
        assert_eq!(
            s.crossing("ap/rolloottori/base/pool/status"),
            Crossing::Exported
        );
        assert_eq!(
            s.crossing("ap/rolloottori/robot/presence"),
            Crossing::Exported
        );
        // The clock ticks at every simulation step: not exported unless asked for.
        assert_eq!(s.crossing("ap/rolloottori/sim/clock"), Crossing::Local);
        assert_eq!(
            s.crossing("ap/rolloottori/base/pool/command"),
            Crossing::Local
        );
        assert_eq!(s.crossing("ap/rolloottori/sim/camera"), Crossing::Local);
        assert_eq!(s.crossing("ap/mary/base/pool/status"), Crossing::Local);
        assert!(!s.accepts_commands());
    }

    #[test]
    fn an_accepted_command_brings_its_reply_and_imports_mirror_other_robots() {
        let s =
            Scope::new(Some("rolloottori"), &args(&["*/pool/command"], &["mary"])).expect("scope");
        assert_eq!(
            s.crossing("ap/rolloottori/ptu/pool/command"),
            Crossing::Accepted
        );
        assert_eq!(
            s.crossing("ap/rolloottori/ptu/pool/reply"),
            Crossing::Exported
        );
        assert_eq!(s.crossing("ap/mary/base/pool/command"), Crossing::Imported);
        assert_eq!(s.crossing("ap/maryx/base/pool/command"), Crossing::Local);
    }

    #[test]
    fn an_operator_imports_its_robot_and_exports_nothing() {
        let s = Scope::new(None, &args(&[], &["rolloottori"])).expect("scope");
        assert_eq!(
            s.crossing("ap/rolloottori/base/pool/command"),
            Crossing::Imported
        );
        assert_eq!(s.crossing("link/wake/x"), Crossing::Local);
    }

    #[test]
    fn patterns_that_name_the_robot_or_a_bad_import_are_refused() {
        let e = Scope::new(Some("r"), &args(&["ap/r/base/pool/command"], &[])).expect_err("bad");
        assert!(e.to_string().contains("after `ap/<robot>/`"), "{e}");
        let e = Scope::new(Some("r"), &args(&[], &["no/slash"])).expect_err("bad");
        assert!(format!("{e:#}").contains("--import `no/slash`"), "{e:#}");
    }

    #[test]
    fn channel_keys_differ_by_service_and_pattern() {
        let a = channel_keys("ap/r/base/pool/status").expect("keys");
        let b = channel_keys("ap/r/ptu/pool/status").expect("keys");
        assert_ne!(a[0], a[1]);
        assert_ne!(a[0], b[0]);
        assert!(
            a[0].starts_with("iox2/v1/channel/") && a[0].ends_with("/*"),
            "{}",
            a[0]
        );
    }

    #[test]
    fn loopback_is_the_default_and_an_unauthenticated_config_is_told_apart() {
        let c = zenoh_config(&BridgeArgs::default(), &[], false).expect("config");
        assert_eq!(
            c.get_json("listen/endpoints").expect("listen"),
            format!("[\"{DEFAULT_LISTEN}\"]")
        );
        assert_eq!(
            c.get_json("scouting/multicast/enabled").expect("scouting"),
            "false"
        );
        assert!(!authenticates(&c));
        let mut c = c;
        c.insert_json5("transport/auth/usrpwd/dictionary_file", "\"/tmp/users\"")
            .expect("set");
        assert!(authenticates(&c));
    }
}
