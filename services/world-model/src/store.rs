//! The world model on disk: one SQLite table with the columns of Table A.2 (plus `kind`), so a
//! person can look with `sqlite3 world.db 'select * from objects'`. An edit is written before it
//! is answered, sensor updates together within [`SAVE_AFTER`] ([`Unsaved`]); read on start, so
//! the model survives a restart.

use std::collections::BTreeSet;
use std::path::Path;
use std::time::{Duration, Instant};

use ipc_types::ptu::{ImageHeader, PixelFormat};
use ipc_types::world::{Gaussian, Shape, WmObject};
use ipc_types::{Name, Stamp};
use rusqlite::{Connection, params};

use crate::model::{Change, WorldModel};

const SCHEMA: &str = "CREATE TABLE IF NOT EXISTS objects (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL,
    kind TEXT NOT NULL,
    node INTEGER NOT NULL,
    placeX REAL, placeY REAL, placeZ REAL, placeA REAL, placeB REAL, placeG REAL,
    placeX_var REAL, placeY_var REAL, placeZ_var REAL, placeA_var REAL, placeB_var REAL, placeG_var REAL,
    placeXY_var REAL, placeXZ_var REAL, placeYZ_var REAL,
    shape TEXT, shape_ratio REAL, size REAL, size_var REAL,
    weight REAL, weight_var REAL, colour REAL, colour_var REAL,
    speedX REAL, speedY REAL, speedG REAL,
    time REAL,
    association1 TEXT, association2 TEXT, association3 TEXT, association4 TEXT, association5 TEXT,
    pic_front INTEGER, pic_back INTEGER,
    existence REAL,
    place_uniform REAL DEFAULT 0,
    regionX0 REAL DEFAULT 0, regionY0 REAL DEFAULT 0, regionX1 REAL DEFAULT 0, regionY1 REAL DEFAULT 0
);
CREATE TABLE IF NOT EXISTS textures (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    object INTEGER NOT NULL,
    face INTEGER NOT NULL,
    width INTEGER NOT NULL,
    height INTEGER NOT NULL,
    format TEXT NOT NULL,
    pixels BLOB NOT NULL,
    time REAL
);
CREATE TABLE IF NOT EXISTS pictures (
    object INTEGER NOT NULL,
    idx INTEGER NOT NULL,
    robotX REAL, robotY REAL, robotG REAL,
    pan REAL, tilt REAL, zoom REAL, hfov REAL, camera_height REAL,
    width INTEGER NOT NULL,
    height INTEGER NOT NULL,
    format TEXT NOT NULL,
    pixels BLOB NOT NULL,
    time REAL,
    PRIMARY KEY (object, idx)
)";

/// The columns of the uniform part of a place (§5.4), for a database from before them.
const UNIFORM_COLUMNS: &str = "ALTER TABLE objects ADD COLUMN place_uniform REAL DEFAULT 0;
ALTER TABLE objects ADD COLUMN regionX0 REAL DEFAULT 0;
ALTER TABLE objects ADD COLUMN regionY0 REAL DEFAULT 0;
ALTER TABLE objects ADD COLUMN regionX1 REAL DEFAULT 0;
ALTER TABLE objects ADD COLUMN regionY1 REAL DEFAULT 0;";

/// A stored texture (Table A.2's pic_front / pic_back name one by id).
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    pub id: u64,
    pub object: u64,
    pub face: u32,
    pub width: u32,
    pub height: u32,
    /// `rgb8` or `gray8`.
    pub format: String,
    pub pixels: Vec<u8>,
}

/// A picture kept for stitching an object's texture (§7.2.2): `view` says where it was taken
/// from (robot pose, pan, tilt, zoom, field of view, camera height), `index` its place in the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Picture {
    pub object: u64,
    pub index: u32,
    pub view: ImageHeader,
    pub pixels: Vec<u8>,
}

/// How a pixel format is named in the store (`rgb8`, `gray8`).
pub fn format_name(f: PixelFormat) -> &'static str {
    match f {
        PixelFormat::Rgb8 => "rgb8",
        PixelFormat::Gray8 => "gray8",
    }
}

fn format_of(s: &str) -> PixelFormat {
    if s == "gray8" {
        PixelFormat::Gray8
    } else {
        PixelFormat::Rgb8
    }
}

#[derive(Debug, thiserror::Error)]
#[error("world model store {path}: {source}")]
pub struct StoreError {
    pub path: String,
    #[source]
    pub source: rusqlite::Error,
}

fn shape_name(s: Shape) -> &'static str {
    match s {
        Shape::Ball => "ball",
        Shape::Cube => "cube",
        Shape::Box => "box",
        Shape::Cone => "cone",
        Shape::Plane => "plane",
        Shape::Cylinder => "cylinder",
    }
}

fn shape_of(s: &str) -> Shape {
    match s {
        "cube" => Shape::Cube,
        "box" => Shape::Box,
        "cone" => Shape::Cone,
        "plane" => Shape::Plane,
        "cylinder" => Shape::Cylinder,
        _ => Shape::Ball,
    }
}

/// How long a sensor update may wait to be written. The wake-up that publishes a snapshot ends
/// at once, so whoever the snapshot woke (an EL, on the same core) is not held up by the disk
/// (docs/reaction-chain.md); the updates of that while are written together in a wake-up of
/// their own. A crash loses at most this much of the sensors' updates, which the sensors make
/// again; an edit or a stored picture is written before it is answered.
pub const SAVE_AFTER: Duration = Duration::from_millis(200);

/// Changes of the model not written yet: the objects to write as they are when written, and
/// those removed.
#[derive(Debug, Default)]
pub struct Unsaved {
    changed: BTreeSet<u64>,
    removed: BTreeSet<u64>,
    since: Option<Instant>,
}

impl Unsaved {
    /// Notes a change made at `now`.
    pub fn note(&mut self, c: &Change, now: Instant) {
        if c.kind == ipc_types::world::WmChangeKind::Removed {
            self.changed.remove(&c.object);
            self.removed.insert(c.object);
        } else {
            self.changed.insert(c.object);
        }
        self.since.get_or_insert(now);
    }

    /// When what is noted should be written: [`SAVE_AFTER`] after the first of it.
    pub fn due(&self) -> Option<Instant> {
        self.since.map(|t| t + SAVE_AFTER)
    }

    /// Writes what is noted, in one transaction, as the model holds it now.
    pub fn save(&mut self, store: &Store, model: &WorldModel) -> Result<(), StoreError> {
        if self.since.is_none() {
            return Ok(());
        }
        let saved: Vec<&WmObject> = self
            .changed
            .iter()
            .filter_map(|id| model.get(*id))
            .collect();
        let removed: Vec<u64> = self.removed.iter().copied().collect();
        store.save_batch(&saved, &removed)?;
        *self = Self::default();
        Ok(())
    }
}

/// The database of one robot's world model.
#[derive(Debug)]
pub struct Store {
    db: Connection,
    path: String,
}

impl Store {
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        let p = path.display().to_string();
        let wrap = |source| StoreError {
            path: p.clone(),
            source,
        };
        let db = Connection::open(path).map_err(wrap)?;
        // A write-ahead log: readers (`sqlite3`, `apctl world x3d`) never block the model, and a
        // batch of changes costs one sync, not one per row.
        db.execute_batch("PRAGMA journal_mode=WAL; PRAGMA synchronous=NORMAL;")
            .map_err(wrap)?;
        db.execute_batch(SCHEMA).map_err(wrap)?;
        // A database written before the uniform part of a place (§5.4) existed gains its columns:
        // every object's uniform part is then none.
        let has_uniform: bool = db
            .prepare("SELECT 1 FROM pragma_table_info('objects') WHERE name = 'place_uniform'")
            .and_then(|mut q| q.exists([]))
            .map_err(wrap)?;
        if !has_uniform {
            db.execute_batch(UNIFORM_COLUMNS).map_err(wrap)?;
        }
        Ok(Self { db, path: p })
    }

    fn err(&self, source: rusqlite::Error) -> StoreError {
        StoreError {
            path: self.path.clone(),
            source,
        }
    }

    /// Stores a batch of changes in one transaction: `saved` written, `removed` deleted.
    pub fn save_batch(&self, saved: &[&WmObject], removed: &[u64]) -> Result<(), StoreError> {
        let tx = self.db.unchecked_transaction().map_err(|e| self.err(e))?;
        for o in saved {
            self.save(o)?;
        }
        for id in removed {
            self.remove(*id)?;
        }
        tx.commit().map_err(|e| self.err(e))
    }

    pub fn save(&self, o: &WmObject) -> Result<(), StoreError> {
        let a = |i: usize| o.associations[i].as_str().to_string();
        // Prepared once per connection: parsing this statement cost more than running it.
        self.db
            .prepare_cached(
                "INSERT OR REPLACE INTO objects VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16,
                 ?17, ?18, ?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26, ?27, ?28, ?29, ?30, ?31, ?32, ?33, ?34, ?35, ?36, ?37, ?38, ?39,
                 ?40, ?41, ?42, ?43, ?44)",
            )
            .and_then(|mut q| {
                q.execute(params![
                    o.id as i64,
                    o.name.as_str(),
                    o.kind.as_str(),
                    o.parent as i64,
                    o.place[0], o.place[1], o.place[2], o.place[3], o.place[4], o.place[5],
                    o.place_var[0], o.place_var[1], o.place_var[2], o.place_var[3], o.place_var[4], o.place_var[5],
                    o.place_cov[0], o.place_cov[1], o.place_cov[2],
                    shape_name(o.shape.known()), o.shape_ratio, o.size.mean, o.size.var,
                    o.weight.mean, o.weight.var, o.colour.mean, o.colour.var,
                    o.speed[0], o.speed[1], o.speed[2],
                    o.time.as_secs_f64(),
                    a(0), a(1), a(2), a(3), a(4),
                    o.texture_front as i64, o.texture_back as i64,
                    o.existence,
                    o.place_uniform,
                    o.place_region[0], o.place_region[1], o.place_region[2], o.place_region[3],
                ])
            })
            .map(|_| ())
            .map_err(|e| self.err(e))
    }

    /// Stores a texture (its `id` is ignored: the store numbers them); returns its id.
    pub fn save_texture(&self, t: &Texture, time: Stamp) -> Result<u64, StoreError> {
        self.db
            .execute(
                "INSERT INTO textures (object, face, width, height, format, pixels, time)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                params![
                    t.object as i64,
                    t.face,
                    t.width,
                    t.height,
                    t.format,
                    t.pixels,
                    time.as_secs_f64()
                ],
            )
            .map_err(|e| self.err(e))?;
        Ok(self.db.last_insert_rowid() as u64)
    }

    pub fn texture(&self, id: u64) -> Result<Option<Texture>, StoreError> {
        let mut q = self
            .db
            .prepare("SELECT id, object, face, width, height, format, pixels FROM textures WHERE id = ?1")
            .map_err(|e| self.err(e))?;
        let mut rows = q
            .query_map(params![id as i64], |r| {
                Ok(Texture {
                    id: r.get::<_, i64>(0)? as u64,
                    object: r.get::<_, i64>(1)? as u64,
                    face: r.get(2)?,
                    width: r.get(3)?,
                    height: r.get(4)?,
                    format: r.get(5)?,
                    pixels: r.get(6)?,
                })
            })
            .map_err(|e| self.err(e))?;
        rows.next().transpose().map_err(|e| self.err(e))
    }

    /// Keeps a picture of `p.object` for stitching, stamped with its own time (else `time`);
    /// one with the same index is replaced.
    pub fn save_picture(&self, p: &Picture, time: Stamp) -> Result<(), StoreError> {
        let v = &p.view;
        self.db
            .execute(
                "INSERT OR REPLACE INTO pictures VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15)",
                params![
                    p.object as i64,
                    p.index,
                    v.robot_pose.x, v.robot_pose.y, v.robot_pose.theta,
                    v.pan, v.tilt, v.zoom, v.hfov, v.camera_height,
                    v.width, v.height, format_name(v.format.known()),
                    p.pixels,
                    // The picture's own stamp (robot time) when it has one.
                    if v.stamp.nanos > 0 { v.stamp } else { time }.as_secs_f64()
                ],
            )
            .map(|_| ())
            .map_err(|e| self.err(e))
    }

    /// Every picture kept of `object`, by index.
    pub fn pictures(&self, object: u64) -> Result<Vec<Picture>, StoreError> {
        let mut q = self
            .db
            .prepare("SELECT * FROM pictures WHERE object = ?1 ORDER BY idx")
            .map_err(|e| self.err(e))?;
        let rows = q
            .query_map(params![object as i64], |r| {
                let f = |i: usize| r.get::<_, f64>(i);
                let format: String = r.get(12)?;
                Ok(Picture {
                    object: r.get::<_, i64>(0)? as u64,
                    index: r.get(1)?,
                    view: ImageHeader {
                        robot_pose: ipc_types::Pose2 {
                            x: f(2)?,
                            y: f(3)?,
                            theta: f(4)?,
                        },
                        pan: f(5)?,
                        tilt: f(6)?,
                        zoom: f(7)?,
                        hfov: f(8)?,
                        camera_height: f(9)?,
                        width: r.get(10)?,
                        height: r.get(11)?,
                        format: format_of(&format).into(),
                        stamp: Stamp::from_secs_f64(f(14)?),
                        ..Default::default()
                    },
                    pixels: r.get(13)?,
                })
            })
            .map_err(|e| self.err(e))?;
        rows.collect::<Result<Vec<_>, _>>().map_err(|e| self.err(e))
    }

    /// Removes the object and the pictures kept of it.
    pub fn remove(&self, id: u64) -> Result<(), StoreError> {
        self.db
            .execute("DELETE FROM objects WHERE id = ?1", params![id as i64])
            .map(|_| ())
            .map_err(|e| self.err(e))?;
        self.db
            .execute("DELETE FROM pictures WHERE object = ?1", params![id as i64])
            .map(|_| ())
            .map_err(|e| self.err(e))
    }

    pub fn load(&self) -> Result<Vec<WmObject>, StoreError> {
        let mut stmt = self
            .db
            .prepare("SELECT * FROM objects ORDER BY id")
            .map_err(|e| self.err(e))?;
        let rows = stmt
            .query_map([], |r| {
                let f = |i: usize| r.get::<_, f64>(i);
                let name: String = r.get(1)?;
                let kind: String = r.get(2)?;
                let shape: String = r.get(19)?;
                let mut associations = [Name::default(); 5];
                for (k, a) in associations.iter_mut().enumerate() {
                    *a = Name::new(&r.get::<_, String>(31 + k)?);
                }
                Ok(WmObject {
                    id: r.get::<_, i64>(0)? as u64,
                    name: Name::new(&name),
                    kind: Name::new(&kind),
                    parent: r.get::<_, i64>(3)? as u64,
                    place: [f(4)?, f(5)?, f(6)?, f(7)?, f(8)?, f(9)?],
                    place_var: [f(10)?, f(11)?, f(12)?, f(13)?, f(14)?, f(15)?],
                    place_cov: [f(16)?, f(17)?, f(18)?],
                    shape: shape_of(&shape).into(),
                    shape_ratio: f(20)?,
                    size: Gaussian {
                        mean: f(21)?,
                        var: f(22)?,
                    },
                    weight: Gaussian {
                        mean: f(23)?,
                        var: f(24)?,
                    },
                    colour: Gaussian {
                        mean: f(25)?,
                        var: f(26)?,
                    },
                    speed: [f(27)?, f(28)?, f(29)?],
                    time: Stamp::from_secs_f64(f(30)?),
                    associations,
                    texture_front: r.get::<_, i64>(36)? as u64,
                    texture_back: r.get::<_, i64>(37)? as u64,
                    existence: f(38)?,
                    place_uniform: f(39)?,
                    place_region: [f(40)?, f(41)?, f(42)?, f(43)?],
                })
            })
            .map_err(|e| self.err(e))?;
        rows.collect::<Result<Vec<_>, _>>().map_err(|e| self.err(e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn objects_survive_a_reopen_with_every_column() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("world.db");
        let mut o = crate::model::blank(7, "Jürgen", "human", 0);
        o.place = [1.0, 2.0, 0.0, 0.0, 0.0, 0.5];
        o.speed = [0.3, 0.0, 0.0];
        o.existence = 0.8;
        o.associations[0] = Name::new("door");
        o.shape = Shape::Cylinder.into();
        o.place_uniform = 0.25;
        o.place_region = [0.0, 1.0, 4.0, 3.5];
        {
            let s = Store::open(&path).expect("open");
            s.save(&o).expect("save");
            s.save(&crate::model::blank(8, "gone", "chair", 0))
                .expect("save");
            s.remove(8).expect("remove");
        }
        let s = Store::open(&path).expect("reopen");
        assert_eq!(s.load().expect("load"), vec![o]);
    }

    /// What waits to be written is written as the model holds it then: the latest of a person's
    /// updates, and an object that changed and was then removed is deleted, not written.
    #[test]
    fn unsaved_changes_are_written_as_the_model_is_when_saved() {
        use ipc_types::world::{WmChangeKind, WmObservation};
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("world.db");
        let store = Store::open(&path).expect("open");
        let mut model = WorldModel::new();
        let mut unsaved = Unsaved::default();
        assert_eq!(unsaved.due(), None, "nothing to write");
        let t0 = Instant::now();
        let mut person = 0;
        for x in [2.0, 2.4] {
            let mut o = WmObservation {
                kind: Name::new("human"),
                source: Name::new("leg-detector"),
                existence: 0.7,
                ..Default::default()
            };
            o.place[0] = x;
            o.place_var = [0.1; 6];
            let c = model.observe(&o);
            person = c.object;
            unsaved.note(&c, t0);
        }
        store
            .save(&crate::model::blank(40, "chair", "chair", 0))
            .expect("an old chair");
        unsaved.note(
            &Change {
                object: 40,
                kind: WmChangeKind::Removed,
            },
            t0 + Duration::from_millis(50),
        );
        assert_eq!(
            unsaved.due(),
            Some(t0 + SAVE_AFTER),
            "due a while after the first change, not the last"
        );
        assert!(store.load().expect("load").iter().all(|o| o.id != person));
        unsaved.save(&store, &model).expect("save");
        assert_eq!(unsaved.due(), None, "all written");
        let kept = store.load().expect("load");
        assert_eq!(kept.iter().find(|o| o.id == person), model.get(person));
        assert!(kept.iter().all(|o| o.id != 40), "the removed chair is gone");
    }

    /// A database from before §5.4's uniform part gains its columns on opening; its objects
    /// load with no uniform part.
    #[test]
    fn a_database_without_the_uniform_columns_is_brought_up_to_date() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("old.db");
        {
            let db = Connection::open(&path).expect("sqlite");
            let old = SCHEMA.replace(
                ",\n    place_uniform REAL DEFAULT 0,\n    regionX0 REAL DEFAULT 0, regionY0 REAL DEFAULT 0, regionX1 REAL DEFAULT 0, regionY1 REAL DEFAULT 0\n",
                "\n",
            );
            assert_ne!(old, SCHEMA, "the old schema lacks the columns");
            db.execute_batch(&old).expect("old schema");
            db.execute(
                "INSERT INTO objects (id, name, kind, node, placeX, placeY, placeZ, placeA, placeB,
                 placeG, placeX_var, placeY_var, placeZ_var, placeA_var, placeB_var, placeG_var,
                 placeXY_var, placeXZ_var, placeYZ_var, shape, shape_ratio, size, size_var,
                 weight, weight_var, colour, colour_var, speedX, speedY, speedG, time,
                 association1, association2, association3, association4, association5,
                 pic_front, pic_back, existence) VALUES (5, 'cup', 'object', 0, 1, 2, 0, 0, 0, 0,
                 .1, .1, .1, .1, .1, .1, 0, 0, 0, 'ball', 0, 0.1, 0, 1, 1, .5, 1, 0, 0, 0, 0,
                 '', '', '', '', '', 0, 0, 0.9)",
                [],
            )
            .expect("an old row");
        }
        let s = Store::open(&path).expect("opens and adds the columns");
        let cup = s.load().expect("load").pop().expect("the cup");
        assert_eq!(
            (cup.id, cup.place_uniform, cup.place_region),
            (5, 0.0, [0.0; 4])
        );
    }

    #[test]
    fn pictures_are_kept_per_object_by_index_and_a_retake_replaces() {
        let dir = tempfile::tempdir().expect("tmp");
        let s = Store::open(&dir.path().join("w.db")).expect("open");
        let pic = |object, index, pan, px: u8| Picture {
            object,
            index,
            view: ImageHeader {
                robot_pose: ipc_types::Pose2 {
                    x: 1.0,
                    y: 2.0,
                    theta: 0.5,
                },
                pan,
                tilt: -0.1,
                zoom: 1.0,
                hfov: 0.8,
                camera_height: 1.15,
                width: 2,
                height: 1,
                format: PixelFormat::Rgb8.into(),
                ..Default::default()
            },
            pixels: vec![px; 6],
        };
        for p in [
            pic(5, 1, 0.1, 1),
            pic(5, 0, 0.2, 2),
            pic(6, 0, 0.3, 3),
            pic(5, 1, 0.4, 4),
        ] {
            s.save_picture(&p, Stamp::default()).expect("save");
        }
        assert_eq!(
            s.pictures(5).expect("read"),
            vec![pic(5, 0, 0.2, 2), pic(5, 1, 0.4, 4)]
        );
        s.remove(5).expect("remove");
        assert!(s.pictures(5).expect("read").is_empty());
        assert_eq!(s.pictures(6).expect("read").len(), 1);
    }

    #[test]
    fn a_texture_is_kept_with_its_size_and_pixels() {
        let dir = tempfile::tempdir().expect("tmp");
        let path = dir.path().join("w.db");
        let px: Vec<u8> = (0..2 * 3 * 3).map(|i| i as u8).collect();
        let id = {
            let s = Store::open(&path).expect("open");
            let t = Texture {
                id: 0,
                object: 5,
                face: 0,
                width: 2,
                height: 3,
                format: "rgb8".into(),
                pixels: px.clone(),
            };
            s.save_texture(&t, Stamp::default()).expect("save")
        };
        let s = Store::open(&path).expect("reopen");
        let t = s.texture(id).expect("read").expect("there");
        assert_eq!((t.object, t.width, t.height, t.pixels), (5, 2, 3, px));
        assert_eq!(s.texture(id + 1).expect("read"), None);
    }
}
