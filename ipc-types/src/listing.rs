//! A pool's full listing (§5.7: "the AP can be queried as to its current state"): its Tasks, its
//! Actions and the explanations of its latest selections. Its structure varies, so it travels
//! encoded by [`crate::codec`] behind a [`crate::pool::PoolListingHeader`].

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "schema", schemars(title = "actionpool.PoolListing"))]
pub struct PoolListing {
    pub resource: String,
    /// `running`, `paused` or `robot paused`.
    pub state: String,
    pub t_ave_s: f64,
    pub selections: u64,
    pub tasks: Vec<TaskRow>,
    pub actions: Vec<ActionRow>,
    /// The latest selections, oldest first.
    pub explanations: Vec<ExplanationRow>,
    /// Tasks that ended, the latest last (as many as the pool keeps on disk): with `tasks`, every
    /// Task the pool ever acknowledged is in one of the two.
    pub ended: Vec<EndedRow>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct EndedRow {
    pub task: u64,
    /// `completed` (with `failed` Actions that ended in errors) or `removed`.
    pub outcome: String,
    pub failed: u32,
}

/// The ELs one pool wants running (the payload of an `ElCommandKind::Sync`): the event-listener
/// makes its instances of that pool equal to this set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct WantedEls {
    pub els: Vec<WantedEl>,
}

/// One EL a pool's Action started (ELstart or a placeholder's) and has not stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct WantedEl {
    pub task: u64,
    /// 0: independent of its Action.
    pub action: u64,
    pub el_id: u64,
    /// The library file it was started from, or "" for an inline one (then `inline` holds its XML).
    pub file: String,
    pub inline: Option<String>,
    /// The object it watches when it names none (its Action's), 0: none.
    pub object: u64,
}

/// Every EL instance the event-listener hosts (§5.3; the thesis's third GUI, Fig. 6.12).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[cfg_attr(feature = "schema", schemars(title = "actionpool.ElListing"))]
pub struct ElListing {
    pub els: Vec<ElRow>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct ElRow {
    pub pool: String,
    pub task: u64,
    /// 0: independent of its Action.
    pub action: u64,
    pub el_id: u64,
    pub name: String,
    pub kind: String,
    pub threshold: Option<f64>,
    pub object: Option<u64>,
    pub file: String,
    pub fired: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct TaskRow {
    pub id: u64,
    pub name: String,
    pub priority: f64,
    /// `active`, `paused` or `finished` (a permanent Task whose sets all ran).
    pub state: String,
    /// Current tPlan set (from 0) and how many there are.
    pub set: u32,
    pub sets: u32,
    pub placeholder: bool,
    pub permanent: bool,
    pub replay: bool,
    /// The Task of another pool whose EL added this placeholder's Action (`base/7`), which it is
    /// paused, resumed and removed with (§5.7.2); empty for none.
    #[serde(default)]
    pub follows: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct ActionRow {
    pub id: u64,
    pub task: u64,
    pub name: String,
    pub file: String,
    /// Priority as selection sees it now.
    pub priority: f64,
    pub t_p: f64,
    pub v_p: f64,
    /// Last reservation estimate, if any.
    pub t_r: Option<f64>,
    pub undone: u32,
    /// The recoverable error that paused it.
    pub paused: Option<String>,
    pub placeholder: bool,
    /// Its stage when it is the running Action.
    pub running: Option<String>,
    /// The named place it reserves at (§7.2.1), once it settled on one.
    pub place: Option<String>,
    /// Where it reserves the Resource (x, y, θ; for the PTU pan, tilt, zoom), when it says.
    pub location: Option<[f64; 3]>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct ExplanationRow {
    pub at_s: f64,
    pub trigger: String,
    pub policy: String,
    pub t_ave_s: f64,
    pub winner: Option<u64>,
    /// The candidates, best first; at most a listing's share of them (see `omitted`).
    pub candidates: Vec<CandidateRow>,
    /// Candidates left out of this listing (all of them are kept by the pool).
    pub omitted: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct CandidateRow {
    pub action: u64,
    pub task: u64,
    pub name: String,
    pub p: f64,
    pub t_p: f64,
    pub v_p: f64,
    pub t_r: f64,
    pub v_r: f64,
    pub t_w: f64,
    pub v_w: f64,
    pub t: f64,
    pub lambda: f64,
    pub running: bool,
}

impl ExplanationRow {
    /// A table a person can read, the winner marked.
    pub fn render(&self) -> String {
        use std::fmt::Write;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "selection at {:.3} s ({}), policy {}, t_ave {:.3} s",
            self.at_s, self.trigger, self.policy, self.t_ave_s
        );
        let _ = writeln!(
            out,
            "  {:1} {:>6} {:>6} {:<24} {:>7} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8}",
            "", "action", "task", "name", "p", "t_p", "v_p", "t_r", "v_r", "t_w", "v_w", "t", "λ"
        );
        for c in &self.candidates {
            let mark = if Some(c.action) == self.winner {
                "*"
            } else {
                " "
            };
            let name: String = c.name.chars().take(24).collect();
            let _ = writeln!(
                out,
                "  {mark} {:>6} {:>6} {:<24} {:>7.3} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.4}{}",
                c.action,
                c.task,
                name,
                c.p,
                c.t_p,
                c.v_p,
                c.t_r,
                c.v_r,
                c.t_w,
                c.v_w,
                c.t,
                c.lambda,
                if c.running { "  (running)" } else { "" }
            );
        }
        if self.omitted > 0 {
            let _ = writeln!(out, "    … and {} more candidates", self.omitted);
        }
        let _ = match self.winner {
            Some(w) => writeln!(out, "  winner: action {w}"),
            None => writeln!(out, "  winner: none"),
        };
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_listing_survives_the_codec() {
        let l = PoolListing {
            resource: "ptu".into(),
            state: "running".into(),
            explanations: vec![ExplanationRow {
                trigger: "Action added".into(),
                winner: Some(3),
                candidates: vec![CandidateRow {
                    action: 3,
                    name: "Track human".into(),
                    lambda: 1.2,
                    ..Default::default()
                }],
                ..Default::default()
            }],
            ..Default::default()
        };
        let bytes = crate::codec::encode(&l);
        assert_eq!(crate::codec::decode::<PoolListing>(&bytes), Ok(l));
        assert!(crate::codec::decode::<PoolListing>(&bytes[..bytes.len() / 2]).is_err());
    }
}
