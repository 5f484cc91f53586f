//! The robot across hosts (docs/bridge.md): two network namespaces joined by a veth pair stand
//! for the robot's computer and an operator's; each has its own iceoryx2 domain, and only Zenoh
//! over TCP joins them.

use std::process::{Command, Output};
use std::time::{Duration, Instant};

use e2e::standin::{Launched, write_visit_library};

/// Two network namespaces joined by a veth pair: `robot` at 10.77.N.1, `operator` at 10.77.N.2.
struct Hosts {
    robot: String,
    operator: String,
    robot_ip: String,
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
    let lib = root.path().join("lib");
    write_visit_library(&lib);
    // The robot accepts pool commands from authenticated peers only (user and password).
    let users = root.path().join("users.txt");
    std::fs::write(&users, "operator:s3cret\n").expect("users");
    let robot_zenoh = root.path().join("robot-zenoh.json5");
    std::fs::write(
        &robot_zenoh,
        format!(
            "{{ transport: {{ auth: {{ usrpwd: {{ user: \"robot\", password: \"r0bot\", dictionary_file: \"{}\" }} }} }} }}",
            users.display()
        ),
    )
    .expect("zenoh config");
    let operator_zenoh = root.path().join("operator-zenoh.json5");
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
    let robot = Launched::start_with(root.path(), &lib, "bridge", &bridge, Some(&hosts.robot));
    robot.line_with("pool-base          running");
    robot.line_with("ap-bridge: ready");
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
    let before = on_robot.matches("Visit").count();
    let stranger = hosts.apctl(&endpoint, None, &["task", "add", "Visit.xml"]);
    assert!(!stranger.status.success(), "{}", text(&stranger));
    assert!(
        String::from_utf8_lossy(&stranger.stderr).contains("no services of robot `test`"),
        "{}",
        text(&stranger)
    );
    std::thread::sleep(Duration::from_secs(1));
    let after = status_with(&robot, "never");
    assert_eq!(after.matches("Visit").count(), before, "{after}");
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
