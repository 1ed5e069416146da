//! The baseline's RMSE regression check: fixed seeds, a checked-in reference of every scenario's
//! metrics (`tasks/reference/baseline_metrics.json`) and the tolerance that decides when a
//! change made the baseline worse.
//!
//! Tolerance: a run is deterministic, so the same code reproduces the reference exactly; what the
//! tolerance must absorb is a legitimate change (a refactor that reorders floating-point
//! operations, a retuned filter) that moves every seed's result by about as much as changing the
//! seed does. The reference therefore records, besides the mean over the test seeds, the spread
//! (standard deviation) of each metric across [`SPREAD_SEEDS`]. A metric regresses when the mean
//! over [`TEST_SEEDS`] exceeds the reference mean by more than three standard errors of that
//! mean (3 sigma / sqrt(n)), with a floor of 2 % of the reference so that metrics with
//! next to no spread do not fail on rounding. A scenario that flew to its end in the reference
//! and fails now is a regression whatever its RMSE.
//!
//! The reference is keyed by scenario name, flown with the default (tuned) gains; a key
//! `name@paper` is the same scenario with the paper's published gains (`tandemlift_baselines::gains`), so
//! that the reproduction with the paper's numbers cannot drift either.
//!
//! Regenerate after an intended change with
//! `cargo run --release -p tandemlift-tasks --example regression_reference`.

use crate::closed_loop::ClosedLoop;
use crate::error::TaskError;
use crate::metrics::Metrics;
use crate::scenarios;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use tandemlift_baselines::gains::GainChoice;

/// Seeds the regression test runs.
pub const TEST_SEEDS: [u64; 3] = [0, 1, 2];
/// Seeds whose spread sets the tolerance (a superset of the test seeds).
pub const SPREAD_SEEDS: [u64; 8] = [0, 1, 2, 3, 4, 5, 6, 7];
/// Metrics the check covers (the paper's figures, plus theta_e).
pub const CHECKED: [&str; 7] = [
    "x_e", "y_e", "theta_e", "eta1", "eta2", "F_Fx_hat", "F_Fy_hat",
];
/// Relative floor of the tolerance.
pub const RELATIVE_FLOOR: f64 = 0.02;
/// Standard errors of the seed mean allowed above the reference.
pub const STANDARD_ERRORS: f64 = 3.0;

/// One scenario's reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioReference {
    /// Mean over [`TEST_SEEDS`] of each checked RMSE.
    pub mean: BTreeMap<String, f64>,
    /// Standard deviation over [`SPREAD_SEEDS`] of each checked RMSE.
    pub spread: BTreeMap<String, f64>,
    /// Test seeds whose run ended early (failed) in the reference.
    pub failed_seeds: Vec<u64>,
}

impl ScenarioReference {
    /// The largest mean over the test seeds that still passes.
    pub fn limit(&self, metric: &str) -> Option<f64> {
        let mean = *self.mean.get(metric)?;
        let spread = self.spread.get(metric).copied().unwrap_or(0.0);
        let n = TEST_SEEDS.len() as f64;
        Some(mean + (STANDARD_ERRORS * spread / n.sqrt()).max(RELATIVE_FLOOR * mean))
    }
}

/// Every scenario's reference, by name.
pub type Reference = BTreeMap<String, ScenarioReference>;

/// Reference keys besides the scenario names: scenarios flown with the paper's gains.
pub const PAPER_GAIN_KEYS: [&str; 1] = ["figure8@paper"];

/// Every key of the reference: each scenario, then [`PAPER_GAIN_KEYS`].
pub fn keys() -> Vec<&'static str> {
    scenarios::NAMES
        .iter()
        .copied()
        .chain(PAPER_GAIN_KEYS)
        .collect()
}

/// Runs the scenario of reference key `scenario` (`name` or `name@gains`) to its end with
/// `seed` and returns its metrics.
pub fn run(scenario: &str, seed: u64) -> Result<Metrics, TaskError> {
    let (name, gains) = match scenario.split_once('@') {
        Some((name, gains)) => (name, GainChoice::parse(gains)?),
        None => (scenario, GainChoice::default()),
    };
    let task = scenarios::by_name_with(name, gains)?;
    let mut run = ClosedLoop::new(&task, seed)?;
    run.advance(f64::INFINITY)?;
    Ok(run.metrics())
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Mean of each checked metric over some runs.
pub fn mean_of(runs: &[Metrics]) -> BTreeMap<String, f64> {
    CHECKED
        .iter()
        .map(|m| {
            let v: Vec<f64> = runs.iter().map(|r| r.rmse[*m]).collect();
            (m.to_string(), mean(&v))
        })
        .collect()
}

/// The reference of one scenario, from runs over [`SPREAD_SEEDS`].
pub fn reference_of(scenario: &str) -> Result<ScenarioReference, TaskError> {
    let runs: Vec<Metrics> = SPREAD_SEEDS
        .iter()
        .map(|&s| run(scenario, s))
        .collect::<Result<_, _>>()?;
    let test_runs: Vec<Metrics> = runs
        .iter()
        .filter(|r| TEST_SEEDS.contains(&r.seed))
        .cloned()
        .collect();
    let spread = CHECKED
        .iter()
        .map(|m| {
            let v: Vec<f64> = runs.iter().map(|r| r.rmse[*m]).collect();
            (m.to_string(), crate::metrics::std_dev(&v))
        })
        .collect();
    Ok(ScenarioReference {
        mean: mean_of(&test_runs),
        spread,
        failed_seeds: test_runs
            .iter()
            .filter(|r| r.failure.is_some())
            .map(|r| r.seed)
            .collect(),
    })
}

/// Compares fresh runs of `scenario` with its reference; returns every regression found.
pub fn check(scenario: &str, reference: &ScenarioReference) -> Result<Vec<String>, TaskError> {
    let runs: Vec<Metrics> = TEST_SEEDS
        .iter()
        .map(|&s| run(scenario, s))
        .collect::<Result<_, _>>()?;
    let mut problems = Vec::new();
    for r in &runs {
        if let Some(why) = &r.failure {
            if !reference.failed_seeds.contains(&r.seed) {
                problems.push(format!("{scenario} seed {} now fails: {why}", r.seed));
            }
        }
    }
    for (metric, now) in mean_of(&runs) {
        let Some(limit) = reference.limit(&metric) else {
            problems.push(format!("{scenario}: no reference for {metric}"));
            continue;
        };
        if now > limit {
            problems.push(format!(
                "{scenario}: RMSE {metric} = {now:.4} over seeds {TEST_SEEDS:?} exceeds the \
                 reference {:.4} + tolerance (limit {limit:.4})",
                reference.mean[&metric]
            ));
        }
    }
    Ok(problems)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limit_is_three_standard_errors_or_two_percent() {
        let r = ScenarioReference {
            mean: [("x_e".to_string(), 0.3)].into(),
            spread: [("x_e".to_string(), 0.03)].into(),
            failed_seeds: vec![],
        };
        let expect = 0.3 + 3.0 * 0.03 / 3f64.sqrt();
        assert!((r.limit("x_e").unwrap() - expect).abs() < 1e-12);
        let tight = ScenarioReference {
            spread: [("x_e".to_string(), 0.0)].into(),
            ..r.clone()
        };
        assert!((tight.limit("x_e").unwrap() - 0.306).abs() < 1e-12);
        assert!(r.limit("nope").is_none());
    }
}
