//! The robot across hosts (docs/bridge.md): two network namespaces joined by a veth pair stand
//! for the robot's computer and an operator's; each has its own iceoryx2 domain, and only Zenoh
//! over TCP joins them.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use e2e::standin::{Launched, action_anywhere, write_visit_library};
use iceoryx2::prelude::*;
use ipc_types::pool::{PoolCommand, PoolCommandKind, PoolReply, PoolStatus};
use ipc_types::services::ServiceNames;
use ipc_types::{Name, ReplyStatus, Resource};
use runtime::channel::{Ipc, Receiver, Sender};

/// Two network namespaces joined by a veth pair: `robot` at 10.77.N.1, `operator` at 10.77.N.2.
struct Hosts {
    robot: String,
    operator: String,
    robot_ip: String,
    /// The robot's end of the veth pair.
    robot_veth: String,
}

fn ip(args: &[&str]) -> Output {
    Command::new("ip")
        .args(args)
        .output()
        .expect("ip (iproute2)")
}

fn must(args: &[&str]) {
    let out = ip(args);
    assert!(
        out.status.success(),
        "ip {}: {} (these tests need root and network namespaces)",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

impl Hosts {
    fn new(tag: &str) -> Self {
        let n = std::process::id() % 250;
        let (robot, operator) = (format!("ap{tag}{n}r"), format!("ap{tag}{n}o"));
        let (veth_r, veth_o) = (format!("v{tag}{n}r"), format!("v{tag}{n}o"));
        for ns in [&robot, &operator] {
            let _ = ip(&["netns", "del", ns]);
            must(&["netns", "add", ns]);
            must(&["-n", ns, "link", "set", "lo", "up"]);
        }
        must(&[
            "link", "add", &veth_r, "netns", &robot, "type", "veth", "peer", "name", &veth_o,
            "netns", &operator,
        ]);
        let robot_ip = format!("10.77.{n}.1");
        must(&[
            "-n",
            &robot,
            "addr",
            "add",
            &format!("{robot_ip}/24"),
            "dev",
            &veth_r,
        ]);
        must(&[
            "-n",
            &operator,
            "addr",
            "add",
            &format!("10.77.{n}.2/24"),
            "dev",
            &veth_o,
        ]);
        must(&["-n", &robot, "link", "set", &veth_r, "up"]);
        must(&["-n", &operator, "link", "set", &veth_o, "up"]);
        Self {
            robot,
            operator,
            robot_ip,
            robot_veth: veth_r,
        }
    }

    /// `apctl --zenoh endpoint [--zenoh-config login] args` for the robot `test`, on the
    /// operator's machine.
    fn apctl(&self, endpoint: &str, login: Option<&str>, args: &[&str]) -> Output {
        let mut all = vec!["--robot", "test", "--zenoh", endpoint];
        all.extend(login.map(|l| ["--zenoh-config", l]).into_iter().flatten());
        all.extend_from_slice(args);
        Command::new("ip")
            .args(["netns", "exec", &self.operator])
            .arg(e2e::binary("apctl"))
            .args(all)
            .current_dir(e2e::repo())
            .output()
            .expect("apctl")
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        // Deleting a namespace deletes the veth pair in it.
        let _ = ip(&["netns", "del", &self.robot]);
        let _ = ip(&["netns", "del", &self.operator]);
    }
}

fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The robot side's pool status once it lists the Task with `id`, or the last one.
fn status_with(robot: &Launched, what: &str) -> String {
    let deadline = Instant::now() + Duration::from_secs(15);
    loop {
        let out = robot.apctl(&["pool", "status", "--pool", "base"]);
        let s = String::from_utf8_lossy(&out.stdout).into_owned();
        if s.contains(what) || Instant::now() > deadline {
            return s;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

#[test]
fn an_operator_on_another_host_reads_and_commands_the_robot_and_a_stranger_cannot() {
    let hosts = Hosts::new("op");
    let root = tempfile::tempdir().expect("tmp");
    // The robot accepts pool commands from authenticated peers only (user and password).
    let (robot, endpoint, operator_zenoh) = logged_in_robot(&hosts, root.path(), "bridge");
    let zenoh_config = operator_zenoh.to_str().expect("utf-8");

    // Pool status from the other host: the same pool, the same (empty) contents.
    let remote = hosts.apctl(
        &endpoint,
        Some(zenoh_config),
        &["pool", "status", "--pool", "base"],
    );
    assert!(remote.status.success(), "{}", text(&remote));
    let local = robot.apctl(&["pool", "status", "--pool", "base"]);
    let first_line = |o: &Output| {
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .next()
            .unwrap_or("")
            .to_string()
    };
    assert_eq!(
        first_line(&remote).split_whitespace().next(),
        first_line(&local).split_whitespace().next(),
        "remote:\n{}\nlocal:\n{}",
        text(&remote),
        text(&local)
    );

    // A Task added from the other host is acknowledged there and runs in the robot's pool.
    let added = hosts.apctl(&endpoint, Some(zenoh_config), &["task", "add", "Visit.xml"]);
    assert!(added.status.success(), "{}", text(&added));
    let on_robot = status_with(&robot, "Visit");
    assert!(
        on_robot.contains("Visit"),
        "the robot's pool:\n{on_robot}\napctl over Zenoh:\n{}",
        text(&added)
    );

    // A stranger without the password does not get in: no status, no command reaches a pool.
    stranger_is_refused(&hosts, &endpoint, None, &robot, &on_robot);
}

/// `task add Visit.xml` from the operator's host with `login` finds no service of the robot, and
/// the robot's pool, which listed `before`, gains no Task.
fn stranger_is_refused(
    hosts: &Hosts,
    endpoint: &str,
    login: Option<&str>,
    robot: &Launched,
    before: &str,
) {
    let stranger = hosts.apctl(endpoint, login, &["task", "add", "Visit.xml"]);
    assert!(!stranger.status.success(), "{}", text(&stranger));
    assert!(
        String::from_utf8_lossy(&stranger.stderr).contains("no services of robot `test`"),
        "{}",
        text(&stranger)
    );
    std::thread::sleep(Duration::from_secs(1));
    let after = status_with(robot, "never");
    assert_eq!(
        after.matches("Visit").count(),
        before.matches("Visit").count(),
        "{after}"
    );
}

#[test]
fn by_default_the_bridge_exports_status_read_only() {
    let hosts = Hosts::new("ro");
    let root = tempfile::tempdir().expect("tmp");
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    let endpoint = format!("tcp/{}:7447", hosts.robot_ip);
    let bridge = format!("\n[bridge]\nlisten = [\"{endpoint}\"]\n");
    let robot = Launched::start_with(root.path(), &lib, "bridgero", &bridge, Some(&hosts.robot));
    robot.line_with("pool-base          running");
    robot.line_with("ap-bridge: ready");

    let remote = hosts.apctl(&endpoint, None, &["pool", "status", "--pool", "base"]);
    assert!(remote.status.success(), "{}", text(&remote));
    // No command channel crosses: apctl on the other host finds none to send on.
    let added = hosts.apctl(&endpoint, None, &["task", "add", "Visit.xml"]);
    assert!(!added.status.success(), "{}", text(&added));
    let on_robot = status_with(&robot, "never");
    assert!(!on_robot.contains("Visit"), "{on_robot}");
}

#[test]
fn a_bridge_that_accepts_commands_without_authentication_refuses_to_start() {
    let out = e2e::run(
        "ap-bridge",
        &[
            "--robot",
            "test",
            "--domain",
            "ap_noauth",
            "--domain-root",
            "/tmp/ap-noauth",
            "--accept",
            "*/pool/command",
            "--listen",
            "none",
        ],
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("needs a Zenoh configuration that authenticates every peer"),
        "{err}"
    );
}

/// A robot in `hosts.robot` whose bridge listens on the veth and accepts pool commands from
/// peers with a user and password; returns it, its endpoint and the operator's Zenoh login file.
fn logged_in_robot(hosts: &Hosts, root: &Path, tag: &str) -> (Launched, String, PathBuf) {
    let lib = root.join("lib");
    write_visit_library(&lib);
    let users = root.join("users.txt");
    std::fs::write(&users, "operator:s3cret\n").expect("users");
    let robot_zenoh = root.join("robot-zenoh.json5");
    std::fs::write(
        &robot_zenoh,
        format!(
            "{{ transport: {{ auth: {{ usrpwd: {{ user: \"robot\", password: \"r0bot\", dictionary_file: \"{}\" }} }} }} }}",
            users.display()
        ),
    )
    .expect("zenoh config");
    let operator_zenoh = root.join("operator-zenoh.json5");
    std::fs::write(
        &operator_zenoh,
        "{ transport: { auth: { usrpwd: { user: \"operator\", password: \"s3cret\" } } } }",
    )
    .expect("zenoh config");
    let endpoint = format!("tcp/{}:7447", hosts.robot_ip);
    let bridge = format!(
        "\n[bridge]\nlisten = [\"{endpoint}\"]\naccept = [\"*/pool/command\"]\nzenoh_config = \"{}\"\n",
        robot_zenoh.display()
    );
    let robot = Launched::start_with(root, &lib, tag, &bridge, Some(&hosts.robot));
    robot.line_with("pool-base          running");
    robot.line_with("ap-bridge: ready");
    (robot, endpoint, operator_zenoh)
}

/// An operator's bridge in `hosts.operator`, mirroring robot `test` into a domain of the
/// test's own, once it says it is ready.
struct OperatorBridge {
    child: std::process::Child,
    domain: runtime::domain::OwnedDomain,
}

impl OperatorBridge {
    fn start(hosts: &Hosts, endpoint: &str, login: &Path, root: &Path) -> Self {
        use std::io::BufRead;
        let domain_root = root.join("operator-domain");
        std::fs::create_dir_all(&domain_root).expect("root");
        let domain = runtime::domain::OwnedDomain::unique("op", &domain_root).expect("domain");
        let mut child = Command::new("ip")
            .args(["netns", "exec", &hosts.operator])
            .arg(e2e::binary("ap-bridge"))
            .args([
                "--operator",
                "--robot",
                "test",
                "--connect",
                endpoint,
                "--domain",
                &domain.prefix,
            ])
            .arg("--domain-root")
            .arg(&domain_root)
            .arg("--zenoh-config")
            .arg(login)
            .stdout(std::process::Stdio::piped())
            .spawn()
            .expect("ap-bridge");
        let stdout = child.stdout.take().expect("stdout");
        let line = std::io::BufReader::new(stdout).lines().next();
        assert!(
            line.as_ref()
                .is_some_and(|l| l.as_ref().is_ok_and(|l| l.starts_with("ready"))),
            "the operator's bridge said {line:?}"
        );
        Self { child, domain }
    }

    fn node(&self) -> Node<Ipc> {
        NodeBuilder::new()
            .config(&self.domain.config)
            .create::<Ipc>()
            .expect("node")
    }
}

impl Drop for OperatorBridge {
    fn drop(&mut self) {
        let _ = nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(self.child.id() as i32),
            nix::sys::signal::Signal::SIGTERM,
        );
        let _ = self.child.wait();
    }
}

#[test]
fn a_write_on_a_read_only_mirror_never_reaches_the_robot_while_an_accepted_one_does() {
    let hosts = Hosts::new("fg");
    let root = tempfile::tempdir().expect("tmp");
    let (robot, endpoint, login) = logged_in_robot(&hosts, root.path(), "bridgefg");
    let operator = OperatorBridge::start(&hosts, &endpoint, &login, root.path());
    let base = Resource::named("base");
    let names = ServiceNames::new("test").expect("names");

    // On the robot: its base pool's status as the robot's own processes read it.
    let robot_config = runtime::domain::config(
        &robot.prefix,
        &robot.domain_root.canonicalize().expect("root"),
    )
    .expect("domain");
    let robot_node = NodeBuilder::new()
        .config(&robot_config)
        .create::<Ipc>()
        .expect("node");
    let status: Receiver<PoolStatus> =
        Receiver::open(&robot_node, &names.pool_status(base)).expect("status");

    // On the operator's machine, a forged status on the mirror of the read-only pool status. It
    // must never reach the robot. (Seen with iceoryx2-link 0.10: even with the bridge's access
    // control rule switched off, its frames reach the robot's Zenoh session but the link ingests
    // none into `pool/status`, for a reason not yet found; the rule is the guard we rely on.)
    let node = operator.node();
    let forged: Sender<PoolStatus> =
        Sender::open(&node, &names.pool_status(base)).expect("the status mirror");
    const FORGED_LIFE: u64 = 0xF0F0_F0F0;
    // A well-formed status (a real one, with another life and count), so that only the bridge
    // can keep it from the robot, not the receiver's checks.
    let mut real = None;
    assert!(
        status
            .wait_until(Duration::from_secs(5), |s| {
                real = Some(*s);
                true
            })
            .expect("status"),
        "the robot's pool sends its status"
    );
    let fake = PoolStatus {
        life: FORGED_LIFE,
        tasks: 99,
        ..real.expect("a status")
    };
    // Forged every 100 ms for 4 s while the robot's side is read (the pool sends its own
    // status once a second, so some of its own come in the same window).
    let mut seen = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(4);
    while Instant::now() < deadline {
        forged.send(fake).expect("send");
        status
            .wait_until(Duration::from_millis(100), |s| {
                seen.push(s.life);
                false
            })
            .expect("status");
    }
    assert!(!seen.is_empty(), "the robot's own status came");
    assert!(
        !seen.contains(&FORGED_LIFE),
        "a forged status reached the robot: {seen:x?}"
    );

    // The accepted command channel carries: a Task added on the mirror is acknowledged.
    let commands: Sender<PoolCommand> =
        Sender::open(&node, &names.pool_command(base)).expect("the command mirror");
    let replies: Receiver<PoolReply> =
        Receiver::open(&node, &names.pool_reply(base)).expect("the reply mirror");
    let cmd = PoolCommand {
        id: 7,
        sender: Name::new("operator"),
        kind: PoolCommandKind::AddTask.into(),
        file: "Visit.xml".into(),
        instances: 1,
        ..Default::default()
    };
    let mut ok = false;
    for _ in 0..20 {
        commands.send(cmd.clone()).expect("send");
        if replies
            .wait_until(Duration::from_millis(500), |r| {
                ok = r.id == 7 && r.status == ReplyStatus::Ok;
                r.id == 7
            })
            .expect("reply")
        {
            break;
        }
    }
    assert!(
        ok,
        "the robot's pool acknowledged the Task sent from the other host"
    );
}

/// The two robots' library: a Task on `alpha` with a monitored and then a mutual remote Action
/// to `beta`'s base pool, and the Action they send.
fn write_two_robot_library(lib: &Path) {
    std::fs::create_dir_all(lib).expect("lib");
    let files = [
        (
            "Together.xml",
            r#"<Task name="Together" priority="0.5" permanent="0" replay="0">
  <Action filename="AskBeta.xml" order="0" wall="0" last="0"/>
  <Action filename="HoldWithBeta.xml" order="1" wall="0" last="1"/>
</Task>
"#
            .to_string(),
        ),
        (
            "AskBeta.xml",
            r#"<Action name="AskBeta" lambda="0.2" time="1, 0.5">
  <Remote pool="beta/base" filename="BetaDwell.xml" mode="monitored"/>
</Action>
"#
            .to_string(),
        ),
        (
            "HoldWithBeta.xml",
            r#"<Action name="HoldWithBeta" lambda="0.2" time="1, 0.5">
  <Remote pool="beta/base" filename="BetaDwell.xml" mode="mutual"/>
</Action>
"#
            .to_string(),
        ),
        ("BetaDwell.xml", action_anywhere("BetaDwell")),
        (
            "HoldLong.xml",
            r#"<Task name="HoldLong" priority="0.5" permanent="0" replay="0">
  <Action filename="HoldWithBetaLong.xml" order="0" wall="0" last="1"/>
</Task>
"#
            .to_string(),
        ),
        (
            "HoldWithBetaLong.xml",
            r#"<Action name="HoldWithBetaLong" lambda="0.2" time="1, 0.5">
  <Remote pool="beta/base" filename="BetaLong.xml" mode="mutual"/>
</Action>
"#
            .to_string(),
        ),
        (
            "BetaLong.xml",
            action_anywhere("BetaLong").replace(
                r#"value="1" name="sleepTime""#,
                r#"value="4" name="sleepTime""#,
            ),
        ),
        (
            "Signal.xml",
            r#"<Task name="Signal" priority="0.5" permanent="0" replay="0">
  <Action filename="Watch.xml" order="0" wall="0" last="1"/>
</Task>
"#
            .to_string(),
        ),
        (
            "Watch.xml",
            action_anywhere("Watch").replace(
                "<Plan>",
                "<ELstart>\n    <ADD EL_ID=\"1\" filename=\"TellBeta.xml\"/>\n  </ELstart>\n  <Plan>",
            ),
        ),
        (
            "TellBeta.xml",
            r#"<ELheader name="Tell beta" threshold="0.3" exeFilename="timer" frequency="10">
  <RESPONSE command="addAction" filename="BetaDwell.xml" pool="beta/base"/>
</ELheader>
"#
            .to_string(),
        ),
    ];
    for (name, text) in files {
        std::fs::write(lib.join(name), text).expect("write");
    }
}

/// The `[bridge]` table of a robot that accepts pool commands from peers with a login (`user`
/// in the shared `users` file) and imports the robot `other`.
fn two_robot_bridge(root: &Path, user: &str, other: &str, endpoints: &str) -> String {
    let users = root.join("users.txt");
    std::fs::write(&users, "alpha:a1pha\nbeta:b3ta\n").expect("users");
    let password = if user == "alpha" { "a1pha" } else { "b3ta" };
    let zenoh = root.join(format!("{user}-zenoh.json5"));
    std::fs::write(
        &zenoh,
        format!(
            "{{ transport: {{ auth: {{ usrpwd: {{ user: \"{user}\", password: \"{password}\", dictionary_file: \"{}\" }} }} }} }}",
            users.display()
        ),
    )
    .expect("zenoh config");
    format!(
        "\n[bridge]\n{endpoints}\naccept = [\"*/pool/command\"]\nimport = [\"{other}\"]\nzenoh_config = \"{}\"\n",
        zenoh.display()
    )
}

/// Robot `alpha` in `hosts.robot`, whose bridge listens, and `beta` in `hosts.operator`, whose
/// bridge connects to it; each accepts the other's pool commands (with a login) and imports the
/// other. alpha also runs the event-listener. Both ready, bridges included.
fn two_robots(hosts: &Hosts, root: &Path, tag: &str) -> (Launched, Launched) {
    let lib = root.join("lib");
    write_two_robot_library(&lib);
    let alpha_at = format!("tcp/{}:7447", hosts.robot_ip);
    let (alpha_root, beta_root) = (root.join("alpha"), root.join("beta"));
    for r in [&alpha_root, &beta_root] {
        std::fs::create_dir_all(r).expect("root");
    }
    let alpha_bridge = two_robot_bridge(
        root,
        "alpha",
        "beta",
        &format!("listen = [\"{alpha_at}\"]"),
    ) + "\n[[service]]\nname = \"event-listener\"\nprogram = \"event-listener\"\nresources = true\nlibrary = true\nrestart = \"always\"\n";
    let beta_bridge = two_robot_bridge(
        root,
        "beta",
        "alpha",
        &format!("listen = [\"none\"]\nconnect = [\"{alpha_at}\"]"),
    );
    let alpha = Launched::start_as(
        "alpha",
        &alpha_root,
        &lib,
        &format!("{tag}a"),
        &alpha_bridge,
        Some(&hosts.robot),
    );
    let beta = Launched::start_as(
        "beta",
        &beta_root,
        &lib,
        &format!("{tag}b"),
        &beta_bridge,
        Some(&hosts.operator),
    );
    for r in [&alpha, &beta] {
        r.line_with("pool-base          running");
        r.line_with("ap-bridge: ready");
    }

    (alpha, beta)
}

/// §5.6.1 across robots: a Task on `alpha`'s base pool sends a monitored and then a mutual remote
/// Action to `beta`'s base pool (`<Remote pool="beta/base">`); each runs on `beta`, and the Task
/// on `alpha` ends completed, told by `beta`'s notices. Then an EL on `alpha` adds an Action to
/// `beta`'s pool (§5.3, a RESPONSE with `pool="beta/base"`), which runs there. The robots are on
/// two hosts, each with its own iceoryx2 domain, joined only by their bridges over Zenoh.
#[test]
fn a_task_and_an_el_on_one_robot_run_their_actions_in_another_robots_pool() {
    let hosts = Hosts::new("tr");
    let root = tempfile::tempdir().expect("tmp");
    let (alpha, beta) = two_robots(&hosts, root.path(), "tr");

    let added = alpha.apctl(&["task", "add", "Together.xml"]);
    assert!(added.status.success(), "{}", text(&added));
    // Both remote Actions run in beta's pool, one after the other; alpha's Task ends when the
    // second (mutual) one is done there.
    let ran = beta.line_with("Task 1 ended: Completed");
    let again = beta.line_with("Task 2 ended: Completed");
    let done = alpha.line_with("Task 1 ended: Completed");
    assert!(done.contains("failed: 0"), "{done}\nbeta: {ran}\n{again}");
    let status = alpha.apctl(&["pool", "status", "--pool", "base"]);
    let status = String::from_utf8_lossy(&status.stdout).into_owned();
    assert!(status.contains("0 Task(s)"), "{status}");

    // An EL on alpha (a timer its Action's ELstart starts) adds an Action to beta's pool, which
    // runs it there.
    let added = alpha.apctl(&["task", "add", "Signal.xml"]);
    assert!(added.status.success(), "{}", text(&added));
    let ran = beta.line_with("Task 3 ended: Completed");
    assert!(ran.contains("failed: 0"), "{ran}");
}

/// Runs `openssl` in `dir` (the lines docs/bridge.md gives for certificates).
fn openssl(dir: &Path, args: &[&str]) {
    let out = Command::new("openssl")
        .args(args)
        .current_dir(dir)
        .output()
        .expect("openssl (these tests make TLS certificates with it)");
    assert!(out.status.success(), "openssl {args:?}: {}", text(&out));
}

/// A certificate authority `ca` in `dir`, and for each `(name, subject_alt_name)` a key and a
/// certificate it signed: `name.key`, `name.pem`.
fn certificates(dir: &Path, ca: &str, hosts: &[(&str, &str)]) {
    std::fs::create_dir_all(dir).expect("dir");
    let (ca_key, ca_pem) = (format!("{ca}.key"), format!("{ca}.pem"));
    openssl(
        dir,
        &[
            "req",
            "-x509",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-days",
            "365",
            "-subj",
            &format!("/CN={ca}"),
            "-keyout",
            &ca_key,
            "-out",
            &ca_pem,
        ],
    );
    for (name, san) in hosts {
        let (key, csr, pem, ext) = (
            format!("{name}.key"),
            format!("{name}.csr"),
            format!("{name}.pem"),
            format!("{name}.ext"),
        );
        std::fs::write(dir.join(&ext), format!("subjectAltName={san}\n")).expect("ext");
        openssl(
            dir,
            &[
                "req",
                "-newkey",
                "rsa:2048",
                "-nodes",
                "-subj",
                &format!("/CN={name}"),
                "-keyout",
                &key,
                "-out",
                &csr,
            ],
        );
        openssl(
            dir,
            &[
                "x509",
                "-req",
                "-in",
                &csr,
                "-CA",
                &ca_pem,
                "-CAkey",
                &ca_key,
                "-CAcreateserial",
                "-days",
                "365",
                "-extfile",
                &ext,
                "-out",
                &pem,
            ],
        );
    }
}

/// A Zenoh configuration for TLS with client certificates: `ca`'s certificate as the root, and
/// `name`'s key and certificate to listen and to connect with.
fn tls_config(dir: &Path, ca: &str, name: &str) -> PathBuf {
    let f = |n: &str| dir.join(n).display().to_string();
    let (key, pem) = (f(&format!("{name}.key")), f(&format!("{name}.pem")));
    let path = dir.join(format!("{name}-zenoh.json5"));
    std::fs::write(
        &path,
        format!(
            "{{ transport: {{ link: {{ tls: {{ root_ca_certificate: \"{}\", enable_mtls: true, \
             listen_private_key: \"{key}\", listen_certificate: \"{pem}\", \
             connect_private_key: \"{key}\", connect_certificate: \"{pem}\" }} }} }} }}",
            f(&format!("{ca}.pem"))
        ),
    )
    .expect("zenoh config");
    path
}

/// Zenoh's TLS with client certificates (`transport.link.tls.enable_mtls`): an operator whose
/// certificate the robot's authority signed adds a Task; one signed by another authority gets
/// no session, so nothing of it reaches a pool.
#[test]
fn with_client_certificates_an_operator_the_robots_authority_signed_commands_and_another_cannot() {
    let hosts = Hosts::new("tl");
    let root = tempfile::tempdir().expect("tmp");
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    let certs = root.path().join("certs");
    let robot_san = format!("IP:{}", hosts.robot_ip);
    certificates(
        &certs,
        "actionpool-ca",
        &[("robot", &robot_san), ("operator", "DNS:operator")],
    );
    certificates(&certs, "other-ca", &[("stranger", "DNS:stranger")]);
    let robot_zenoh = tls_config(&certs, "actionpool-ca", "robot");
    let operator_zenoh = tls_config(&certs, "actionpool-ca", "operator");
    let stranger_zenoh = tls_config(&certs, "other-ca", "stranger");
    let endpoint = format!("tls/{}:7447", hosts.robot_ip);
    let bridge = format!(
        "\n[bridge]\nlisten = [\"{endpoint}\"]\naccept = [\"*/pool/command\"]\nzenoh_config = \"{}\"\n",
        robot_zenoh.display()
    );
    let robot = Launched::start_with(root.path(), &lib, "bridgetls", &bridge, Some(&hosts.robot));
    robot.line_with("pool-base          running");
    robot.line_with("ap-bridge: ready");

    let login = operator_zenoh.to_str().expect("utf-8");
    let added = hosts.apctl(&endpoint, Some(login), &["task", "add", "Visit.xml"]);
    assert!(added.status.success(), "{}", text(&added));
    let on_robot = status_with(&robot, "Visit");
    assert!(on_robot.contains("Visit"), "{on_robot}");

    let login = stranger_zenoh.to_str().expect("utf-8");
    stranger_is_refused(&hosts, &endpoint, Some(login), &robot, &on_robot);
}

/// Waits until `robot`'s base pool runs `name`; panics after 30 s.
fn runs(robot: &Launched, name: &str) {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let out = robot.apctl(&["pool", "status", "--pool", "base"]);
        let s = String::from_utf8_lossy(&out.stdout).into_owned();
        if s.contains(name) {
            return;
        }
        assert!(Instant::now() < deadline, "{name} never ran:\n{s}");
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// The link between two robots cut while a mutual remote Action runs on the other robot: first
/// the veth taken down for 5 s, then the listening robot's bridge killed with SIGKILL (the
/// launcher restarts it). Each time the pools' messages are sent again until answered (a pool's
/// outbox gives none up), and when the link is back the origin's Task ends completed: nothing
/// acknowledged is lost.
#[test]
fn a_remote_action_across_a_cut_link_ends_once_the_link_is_back() {
    let hosts = Hosts::new("lc");
    let root = tempfile::tempdir().expect("tmp");
    let (alpha, beta) = two_robots(&hosts, root.path(), "lc");

    let added = alpha.apctl(&["task", "add", "HoldLong.xml"]);
    assert!(added.status.success(), "{}", text(&added));
    runs(&beta, "BetaLong");
    must(&["-n", &hosts.robot, "link", "set", &hosts.robot_veth, "down"]);
    std::thread::sleep(Duration::from_secs(5));
    must(&["-n", &hosts.robot, "link", "set", &hosts.robot_veth, "up"]);
    let done = alpha.line_within("Task 1 ended: Completed", Duration::from_secs(90));
    assert!(done.contains("failed: 0"), "{done}");

    let added = alpha.apctl(&["task", "add", "HoldLong.xml"]);
    assert!(added.status.success(), "{}", text(&added));
    runs(&beta, "BetaLong");
    let bridge = alpha.apctl(&["service", "list"]);
    let listing = String::from_utf8_lossy(&bridge.stdout).into_owned();
    // Columns: service, program, state, pid, restarts.
    let pid: i32 = (listing.lines())
        .find(|l| l.starts_with("bridge "))
        .and_then(|l| l.split_whitespace().nth(3)?.parse().ok())
        .unwrap_or_else(|| panic!("no bridge pid in\n{listing}"));
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(pid),
        nix::sys::signal::Signal::SIGKILL,
    )
    .expect("kill the bridge");
    alpha.line_with("bridge exited (signal: 9");
    let done = alpha.line_within("Task 2 ended: Completed", Duration::from_secs(90));
    assert!(done.contains("failed: 0"), "{done}");
}
