//! The world model as the `wm_read`, `wm_write` and `wm_query` uTasks see it (thesis §5.4,
//! appendix A): attributes by their Table A.2 column names, read from the published snapshot and
//! written back as an edit.

use ipc_types::world::{WmObject, fields};

/// The attributes a uTask may read or write, by their Table A.2 column names.
pub const ATTRIBUTES: &[&str] = &[
    "name",
    "kind",
    "node",
    "placeX",
    "placeY",
    "placeZ",
    "placeA",
    "placeB",
    "placeG",
    "place_uniform",
    "regionX0",
    "regionY0",
    "regionX1",
    "regionY1",
    "size",
    "weight",
    "colour",
    "speedX",
    "speedY",
    "speedG",
    "existence",
    "pic_front",
    "pic_back",
    "time",
];

/// The uniform part's region (§5.4) by its corners' coordinates, in `place_region`'s order.
const REGION: [&str; 4] = ["regionX0", "regionY0", "regionX1", "regionY1"];

/// The value of `attribute` of `o`, as a plan variable holds it.
pub fn read(o: &WmObject, attribute: &str) -> Result<String, String> {
    Ok(match attribute {
        "name" => o.name.as_str().to_string(),
        "kind" => o.kind.as_str().to_string(),
        "node" => o.parent.to_string(),
        "placeX" => o.place[0].to_string(),
        "placeY" => o.place[1].to_string(),
        "placeZ" => o.place[2].to_string(),
        "placeA" => o.place[3].to_string(),
        "placeB" => o.place[4].to_string(),
        "placeG" => o.place[5].to_string(),
        "place_uniform" => o.place_uniform.to_string(),
        "regionX0" | "regionY0" | "regionX1" | "regionY1" => {
            o.place_region[REGION.iter().position(|a| *a == attribute).unwrap_or(0)].to_string()
        }
        "size" => o.size.mean.to_string(),
        "weight" => o.weight.mean.to_string(),
        "colour" => o.colour.mean.to_string(),
        "speedX" => o.speed[0].to_string(),
        "speedY" => o.speed[1].to_string(),
        "speedG" => o.speed[2].to_string(),
        "existence" => o.existence.to_string(),
        "pic_front" => o.texture_front.to_string(),
        "pic_back" => o.texture_back.to_string(),
        "time" => o.time.as_secs_f64().to_string(),
        other => return Err(unknown(other)),
    })
}

fn unknown(a: &str) -> String {
    format!(
        "`{a}` is no world-model attribute (known: {})",
        ATTRIBUTES.join(", ")
    )
}

/// Sets `attribute` of `o` to `value`; returns the edit's field bit.
pub fn write(o: &mut WmObject, attribute: &str, value: &str) -> Result<u64, String> {
    let num = || {
        value
            .trim()
            .parse::<f64>()
            .map_err(|_| format!("`{value}` is not a number for `{attribute}`"))
    };
    let int = || {
        value
            .trim()
            .parse::<u64>()
            .map_err(|_| format!("`{value}` is not an object id for `{attribute}`"))
    };
    Ok(match attribute {
        "name" => {
            o.name = ipc_types::Name::new(value);
            fields::NAME
        }
        "kind" => {
            o.kind = ipc_types::Name::new(value);
            fields::KIND
        }
        "node" => {
            o.parent = int()?;
            fields::PARENT
        }
        "placeX" | "placeY" | "placeZ" | "placeA" | "placeB" | "placeG" => {
            let i = ["placeX", "placeY", "placeZ", "placeA", "placeB", "placeG"]
                .iter()
                .position(|a| *a == attribute)
                .unwrap_or(0);
            o.place[i] = num()?;
            fields::PLACE
        }
        "place_uniform" => {
            let w = num()?;
            if !(0.0..=1.0).contains(&w) {
                return Err(format!("place_uniform {w} is not a weight from 0 to 1"));
            }
            o.place_uniform = w;
            fields::PLACE
        }
        "regionX0" | "regionY0" | "regionX1" | "regionY1" => {
            let i = REGION.iter().position(|a| *a == attribute).unwrap_or(0);
            o.place_region[i] = num()?;
            fields::PLACE
        }
        "size" => {
            o.size.mean = num()?;
            fields::SIZE
        }
        "weight" => {
            o.weight.mean = num()?;
            fields::WEIGHT
        }
        "colour" => {
            o.colour.mean = num()?;
            fields::COLOUR
        }
        "speedX" | "speedY" | "speedG" => {
            let i = ["speedX", "speedY", "speedG"]
                .iter()
                .position(|a| *a == attribute)
                .unwrap_or(0);
            o.speed[i] = num()?;
            fields::SPEED
        }
        "existence" => {
            let p = num()?;
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("existence {p} is not a probability"));
            }
            o.existence = p;
            fields::EXISTENCE
        }
        "pic_front" => {
            o.texture_front = int()?;
            fields::TEXTURES
        }
        "pic_back" => {
            o.texture_back = int()?;
            fields::TEXTURES
        }
        "time" => return Err("`time` is the world model's to set".into()),
        other => return Err(unknown(other)),
    })
}

/// A query: objects matching every given criterion, nearest to (x, y) first when a point is given.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Query {
    pub kind: Option<String>,
    pub name: Option<String>,
    pub near: Option<(f64, f64, f64)>,
}

/// Matching object ids, nearest first (by id without a point). The world (0) and the robot (1)
/// are never matches.
pub fn query<'a>(objects: impl Iterator<Item = &'a WmObject>, q: &Query) -> Vec<u64> {
    let mut hits: Vec<(f64, u64)> = objects
        .filter(|o| o.id > 1)
        .filter(|o| q.kind.as_ref().is_none_or(|k| o.kind.as_str() == k))
        .filter(|o| q.name.as_ref().is_none_or(|n| o.name.as_str() == n))
        .filter_map(|o| match q.near {
            None => Some((o.id as f64, o.id)),
            Some((x, y, r)) => {
                let d = (o.place[0] - x).hypot(o.place[1] - y);
                (d <= r).then_some((d, o.id))
            }
        })
        .collect();
    hits.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    hits.into_iter().map(|(_, id)| id).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(id: u64, kind: &str, x: f64) -> WmObject {
        WmObject {
            id,
            name: ipc_types::Name::new(&format!("o{id}")),
            kind: ipc_types::Name::new(kind),
            place: [x, 0.0, 0.0, 0.0, 0.0, 0.0],
            existence: 0.5,
            ..Default::default()
        }
    }

    #[test]
    fn every_attribute_reads_and_writes_back() {
        for a in ATTRIBUTES.iter().filter(|a| **a != "time") {
            let mut o = obj(2, "cup", 1.0);
            let value = if matches!(*a, "name" | "kind") {
                "x"
            } else {
                "1"
            };
            let field = write(&mut o, a, value).unwrap_or_else(|e| panic!("{a}: {e}"));
            assert_ne!(field, 0, "{a}");
            assert_eq!(read(&o, a).expect(a).trim_end_matches(".0"), value, "{a}");
        }
        let mut o = obj(2, "cup", 1.0);
        assert!(write(&mut o, "existence", "1.5").is_err());
        assert!(write(&mut o, "placeX", "far").is_err());
        assert!(
            read(&o, "colour_name")
                .expect_err("unknown")
                .contains("placeX")
        );
    }

    #[test]
    fn a_query_filters_and_sorts_by_distance() {
        let all = [
            obj(1, "robot", 0.0),
            obj(2, "human", 3.0),
            obj(3, "human", 1.0),
            obj(4, "cup", 0.5),
        ];
        let q = Query {
            kind: Some("human".into()),
            near: Some((0.0, 0.0, 5.0)),
            ..Default::default()
        };
        assert_eq!(query(all.iter(), &q), [3, 2]);
        let q = Query {
            near: Some((0.0, 0.0, 0.8)),
            ..Default::default()
        };
        assert_eq!(query(all.iter(), &q), [4], "the robot is never a match");
    }
}
