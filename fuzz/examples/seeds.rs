//! Writes the first inputs of the `listing` target into `fuzz/corpus/listing/`: one encoded
//! message of each kind, so the fuzzer starts from well-formed ones.
//!
//!     cargo run -p fuzz --example seeds

use ipc_types::launch::{ServiceListing, ServiceRow};
use ipc_types::listing::{ActionRow, ElListing, ElRow, PoolListing, TaskRow};

fn main() -> std::io::Result<()> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/listing");
    std::fs::create_dir_all(&dir)?;
    let pool = PoolListing {
        resource: "base".into(),
        state: "running".into(),
        t_ave_s: 5.0,
        selections: 3,
        tasks: vec![TaskRow {
            id: 1,
            name: "Visit".into(),
            ..Default::default()
        }],
        actions: vec![ActionRow {
            id: 1,
            task: 1,
            name: "Goto place".into(),
            place: Some("desk".into()),
            location: Some([1.0, 2.0, 0.5]),
            ..Default::default()
        }],
        ..Default::default()
    };
    std::fs::write(dir.join("pool"), ipc_types::codec::encode(&pool))?;
    let els = ElListing {
        els: vec![ElRow {
            pool: "ptu".into(),
            task: 3,
            el_id: 10,
            ..Default::default()
        }],
    };
    std::fs::write(dir.join("els"), ipc_types::codec::encode(&els))?;
    let services = ServiceListing {
        robot: "rolloottori".into(),
        services: vec![ServiceRow {
            name: "sim".into(),
            program: "sim".into(),
            state: "running".into(),
            pid: Some(42),
            restarts: 1,
        }],
    };
    std::fs::write(dir.join("services"), ipc_types::codec::encode(&services))?;
    Ok(())
}
