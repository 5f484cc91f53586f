//! Execution-time statistics (thesis §5.2, Table 6.3 `time` and `lambda`): the expected aPlan time
//! t_p and its variance v_p per Action kind, and t_ave, the Resource's average context-switch time.

/// An exponentially weighted mean and variance: each new sample weighs `lambda`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub mean: f64,
    pub variance: f64,
    /// Samples seen.
    pub runs: u64,
}

impl Estimate {
    pub const fn new(mean: f64, variance: f64) -> Self {
        Self {
            mean,
            variance,
            runs: 0,
        }
    }

    /// Adds one sample with weight `lambda` (0 < lambda ≤ 1): the mean moves `lambda` of the way to
    /// the sample, and the variance follows the same weighting.
    pub fn update(&mut self, sample: f64, lambda: f64) {
        let w = lambda.clamp(f64::MIN_POSITIVE, 1.0);
        let diff = sample - self.mean;
        self.mean += w * diff;
        self.variance = (1.0 - w) * (self.variance + w * diff * diff);
        self.runs += 1;
    }
}

/// Statistics of one Action kind (its file): execution time, and how often selection chose it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KindStats {
    pub time: Estimate,
    pub chosen: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// §5.2 / Table 6.3: "lambda — update weighting for the execution time".
    #[test]
    fn execution_time_moves_by_lambda_towards_each_run() {
        let mut e = Estimate::new(10.0, 4.0);
        e.update(20.0, 0.1);
        assert!((e.mean - 11.0).abs() < 1e-12);
        // (1 - 0.1) * (4 + 0.1 * 100) = 12.6
        assert!((e.variance - 12.6).abs() < 1e-12);
        assert_eq!(e.runs, 1);
    }

    #[test]
    fn weight_one_forgets_the_past() {
        let mut e = Estimate::new(10.0, 4.0);
        e.update(3.0, 1.0);
        assert_eq!((e.mean, e.variance), (3.0, 0.0));
    }

    #[test]
    fn repeated_equal_runs_converge_with_shrinking_variance() {
        let mut e = Estimate::new(0.0, 100.0);
        for _ in 0..200 {
            e.update(5.0, 0.2);
        }
        assert!((e.mean - 5.0).abs() < 1e-9);
        assert!(e.variance < 1e-9);
    }
}
