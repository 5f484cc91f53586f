//! One of the `fuzz` crate's targets, named by the first argument, under AFL++ (stable toolchain).
//!
//!     cargo afl fuzz -i ../corpus/task_file -o /tmp/afl-task_file target/release/afl-target task_file

fn main() {
    let name = std::env::args().nth(1).unwrap_or_default();
    let Some(&(_, target)) = fuzz::TARGETS.iter().find(|(n, _)| *n == name) else {
        let names: Vec<&str> = fuzz::TARGETS.iter().map(|(n, _)| *n).collect();
        eprintln!("afl-target: name a target: {}", names.join(", "));
        std::process::exit(2);
    };
    afl::fuzz!(|data: &[u8]| target(data));
}
