//! Action selection, thesis §5.2, eq. 5.1: λ = p + exp(−t / t_ave), with
//! t = t_p + t_r + √(v_p + v_r) for the running Action and t = t_p + t_r + t_w + √(v_p + v_r + v_w)
//! for the others; chosen greedily, by roulette or exploratorily (favouring rarely chosen kinds).
//! Every selection is explained: each candidate's terms and the winner.

/// How the winner is picked from the candidates' values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Policy {
    /// The highest λ (ties: the running Action, then the oldest).
    #[default]
    Greedy,
    /// At random, with probability proportional to λ (§5.2 "roulette selection").
    Roulette,
    /// The highest λ plus a bonus for kinds chosen rarely (§5.2, §8.1 "exploratory").
    Exploratory,
}

impl Policy {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "greedy" => Some(Self::Greedy),
            "roulette" => Some(Self::Roulette),
            "exploratory" => Some(Self::Exploratory),
            _ => None,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Self::Greedy => "greedy",
            Self::Roulette => "roulette",
            Self::Exploratory => "exploratory",
        }
    }
}

/// Weight of the exploration bonus: c / √(1 + times chosen).
pub const EXPLORATION_WEIGHT: f64 = 0.5;

/// The terms of eq. 5.1 for one candidate.
#[derive(Debug, Clone, PartialEq)]
pub struct Terms {
    pub action: u64,
    pub task: u64,
    /// The Action's kind (its file), as an index the pool names (kinds are never forgotten).
    pub kind: usize,
    /// Priority after inheritance, focus raise and aging.
    pub p: f64,
    pub t_p: f64,
    pub v_p: f64,
    pub t_r: f64,
    pub v_r: f64,
    /// Wind-up of the running Action; zero for the running Action itself.
    pub t_w: f64,
    pub v_w: f64,
    pub running: bool,
    /// Times selection chose this kind before (for the exploratory policy).
    pub chosen: u64,
    /// t of eq. 5.1.
    pub t: f64,
    /// λ of eq. 5.1.
    pub lambda: f64,
    /// The value the policy ranked by (λ, or λ plus the exploration bonus).
    pub score: f64,
}

impl Terms {
    /// Evaluates eq. 5.1.
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        action: u64,
        task: u64,
        kind: usize,
        p: f64,
        (t_p, v_p): (f64, f64),
        (t_r, v_r): (f64, f64),
        (t_w, v_w): (f64, f64),
        running: bool,
        chosen: u64,
        t_ave: f64,
        policy: Policy,
    ) -> Self {
        let (t_w, v_w) = if running { (0.0, 0.0) } else { (t_w, v_w) };
        let t = t_p + t_r + t_w + (v_p + v_r + v_w).max(0.0).sqrt();
        let lambda = p + (-t / t_ave.max(f64::MIN_POSITIVE)).exp();
        let score = match policy {
            Policy::Exploratory => lambda + EXPLORATION_WEIGHT / ((1 + chosen) as f64).sqrt(),
            Policy::Greedy | Policy::Roulette => lambda,
        };
        Self {
            action,
            task,
            kind,
            p,
            t_p,
            v_p,
            t_r,
            v_r,
            t_w,
            v_w,
            running,
            chosen,
            t,
            lambda,
            score,
        }
    }
}

/// The seeded generator selection draws from (SplitMix64): selection is reproducible for a seed.
pub type Rng = seeded_rng::SplitMix64;

/// Picks the winner's index among `candidates` (in the pool's order: oldest first).
pub fn choose(candidates: &[Terms], policy: Policy, rng: &mut Rng) -> Option<usize> {
    if candidates.is_empty() {
        return None;
    }
    match policy {
        Policy::Greedy | Policy::Exploratory => {
            let mut best = 0;
            for (i, c) in candidates.iter().enumerate().skip(1) {
                let b = &candidates[best];
                if c.score > b.score || (c.score == b.score && c.running && !b.running) {
                    best = i;
                }
            }
            Some(best)
        }
        Policy::Roulette => {
            let scores: Vec<f64> = candidates.iter().map(|c| c.score).collect();
            roulette(&scores, rng)
        }
    }
}

/// §5.2 roulette: an index drawn with probability in proportion to its score (one draw).
pub fn roulette(scores: &[f64], rng: &mut Rng) -> Option<usize> {
    if scores.is_empty() {
        return None;
    }
    // λ can be below zero with negative priorities: shift so every candidate has a chance.
    let shift = scores
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min)
        .min(0.0);
    let total: f64 = scores.iter().map(|s| s - shift + 1e-9).sum();
    let mut x = rng.uniform() * total;
    for (i, s) in scores.iter().enumerate() {
        let w = s - shift + 1e-9;
        if x < w {
            return Some(i);
        }
        x -= w;
    }
    Some(scores.len() - 1)
}

/// Why one selection chose what it chose.
#[derive(Debug, Clone, PartialEq)]
pub struct Explanation {
    /// Pool clock [s] when it was decided.
    pub at: f64,
    /// What started it (an Action added, one removed, the Resource moved, …).
    pub trigger: String,
    pub policy: Policy,
    pub t_ave: f64,
    /// The best candidates (at most [`crate::pool::EXPLAINED`], with the winner and the running
    /// Action), in the pool's order.
    pub candidates: Vec<Terms>,
    /// How many candidates were weighed in all.
    pub considered: usize,
    /// The chosen Action; `None` when nothing could be chosen.
    pub winner: Option<u64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn terms(action: u64, p: f64, t_p: f64, t_r: f64, running: bool) -> Terms {
        Terms::evaluate(
            action,
            1,
            action as usize,
            p,
            (t_p, 0.0),
            (t_r, 0.0),
            (2.0, 0.0),
            running,
            0,
            10.0,
            Policy::Greedy,
        )
    }

    /// §5.2 eq. 5.1 with its two cases.
    #[test]
    fn eq_5_1_adds_wind_up_only_for_actions_other_than_the_running_one() {
        let other = Terms::evaluate(
            1,
            1,
            0,
            0.5,
            (3.0, 4.0),
            (2.0, 5.0),
            (1.0, 7.0),
            false,
            0,
            10.0,
            Policy::Greedy,
        );
        assert!((other.t - (3.0 + 2.0 + 1.0 + 4.0)).abs() < 1e-12);
        assert!((other.lambda - (0.5 + (-1.0f64).exp())).abs() < 1e-12);
        let running = Terms::evaluate(
            1,
            1,
            0,
            0.5,
            (3.0, 4.0),
            (2.0, 5.0),
            (1.0, 7.0),
            true,
            0,
            10.0,
            Policy::Greedy,
        );
        assert!((running.t - (3.0 + 2.0 + 3.0)).abs() < 1e-12);
        assert_eq!((running.t_w, running.v_w), (0.0, 0.0));
    }

    /// §5.2: "even actions with a lower level of priority will be executed as long as their
    /// execution time is significantly shorter".
    #[test]
    fn a_much_shorter_lower_priority_action_can_win() {
        let far_important = terms(1, 0.2, 60.0, 60.0, false);
        let near_minor = terms(2, 0.1, 1.0, 0.0, false);
        let mut rng = Rng::new(1);
        assert_eq!(
            choose(&[far_important, near_minor], Policy::Greedy, &mut rng),
            Some(1)
        );
    }

    #[test]
    fn greedy_ties_go_to_the_running_action_then_the_oldest() {
        let mut rng = Rng::new(1);
        let a = terms(1, 0.5, 1.0, 0.0, true);
        let mut b = a.clone();
        b.running = false;
        b.action = 2;
        assert_eq!(
            choose(&[b.clone(), a.clone()], Policy::Greedy, &mut rng),
            Some(1)
        );
        let mut c = b.clone();
        c.action = 3;
        assert_eq!(choose(&[b, c], Policy::Greedy, &mut rng), Some(0));
    }

    /// §5.2 roulette: higher λ is chosen more often, every candidate sometimes; seeded.
    #[test]
    fn roulette_follows_the_values_and_repeats_for_a_seed() {
        let cands = [
            terms(1, 0.0, 10.0, 0.0, false),
            terms(2, 1.0, 0.0, 0.0, false),
        ];
        let mut rng = Rng::new(7);
        let mut wins = [0u32; 2];
        for _ in 0..2000 {
            wins[choose(&cands, Policy::Roulette, &mut rng).expect("a winner")] += 1;
        }
        assert!(wins[1] > wins[0] * 5, "{wins:?}");
        assert!(wins[0] > 0, "{wins:?}");
        let run = |seed| {
            let mut rng = Rng::new(seed);
            (0..50)
                .map(|_| choose(&cands, Policy::Roulette, &mut rng))
                .collect::<Vec<_>>()
        };
        assert_eq!(run(3), run(3));
    }

    /// §5.2 / §8.1 exploratory: a kind chosen rarely beats an equal one chosen often.
    #[test]
    fn exploratory_favours_rarely_chosen_kinds() {
        let eval = |action, chosen| {
            Terms::evaluate(
                action,
                1,
                0,
                0.5,
                (1.0, 0.0),
                (1.0, 0.0),
                (0.0, 0.0),
                false,
                chosen,
                10.0,
                Policy::Exploratory,
            )
        };
        let mut rng = Rng::new(1);
        assert_eq!(
            choose(&[eval(1, 50), eval(2, 0)], Policy::Exploratory, &mut rng),
            Some(1)
        );
    }
}
