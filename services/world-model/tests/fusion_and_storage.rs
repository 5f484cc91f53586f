//! Observations fused into the model are what comes back from its database (thesis §5.4–5.5).

use ipc_types::Name;
use ipc_types::world::{ROBOT, WmObservation};
use world_model::model::WorldModel;
use world_model::store::Store;

#[test]
fn a_tracked_person_is_stored_and_comes_back_after_a_restart() {
    let dir = tempfile::tempdir().expect("tmp");
    let path = dir.path().join("world.db");
    let mut model = WorldModel::new();
    let store = Store::open(&path).expect("open");
    let mut person = None;
    for (x, var) in [(2.0, 0.5), (2.2, 0.5), (2.1, 0.2)] {
        let mut o = WmObservation {
            kind: Name::new("human"),
            source: Name::new("leg-detector"),
            existence: 0.7,
            ..Default::default()
        };
        o.place[0] = x;
        o.place_var = [var; 6];
        let change = model.observe(&o);
        person = Some(change.object);
        store
            .save(model.get(change.object).expect("object"))
            .expect("save");
    }
    let id = person.expect("a person");
    assert_ne!(id, ROBOT);
    drop(store);
    let again = WorldModel::from_objects(Store::open(&path).expect("reopen").load().expect("load"));
    let p = again.get(id).expect("back");
    assert_eq!(p.kind.as_str(), "human");
    assert!(
        p.place[0] > 2.0 && p.place[0] < 2.2 && p.place_var[0] < 0.2,
        "{p:?}"
    );
    assert!(
        p.existence > 0.9,
        "three agreeing sightings: {}",
        p.existence
    );
}
