//! The random training scenario: references, payloads and disturbance rows drawn from a seed.

use super::config::RANDOM_SCENARIO;
use crate::error::TaskError;
use crate::scenarios::{self, RefSpec, ScenarioSpec};
use nalgebra::Vector2;
use tandemlift_baselines::gains::GainChoice;
use tandemlift_baselines::minsnap::MinSnap;
use tandemlift_env::disturbance::DisturbanceConfig;
use tandemlift_env::rng::{stream, Rng};

/// Ranges of the random training scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomScenarioConfig {
    /// Number of waypoints, inclusive range.
    pub waypoints: (usize, usize),
    /// Waypoints lie in [-half_box, half_box]^2 [m].
    pub half_box: f64,
    /// Shortest distance between consecutive waypoints [m].
    pub min_leg: f64,
    /// Peak reference speed range, `MinSnap::with_speed` [m/s].
    pub speed: (f64, f64),
    /// Payload mass range [kg].
    pub payload_mass: (f64, f64),
    /// Cable length range, drawn separately for each cable [m].
    pub cable_length: (f64, f64),
}

impl Default for RandomScenarioConfig {
    fn default() -> Self {
        Self {
            waypoints: (3, 6),
            half_box: 5.0,
            min_leg: 1.5,
            speed: (0.3, 0.8),
            payload_mass: (0.4, 0.6),
            cable_length: (0.15, 0.22),
        }
    }
}

/// A random training scenario from `seed`: 3-6 waypoints in a 10 m box joined by minimum snap at
/// a random peak speed (sec. VII-B), a random row (or none) of the paper's disturbance table, and
/// domain-randomised payload mass and cable lengths. Plant, gains and the baseline's models are
/// those of the simulation scenarios; the baseline's models take the drawn values (as
/// `ClosedLoop::new` gives them the plant's).
pub fn random_spec(
    cfg: &RandomScenarioConfig,
    gains: GainChoice,
    seed: u64,
) -> Result<ScenarioSpec, TaskError> {
    let mut spec = scenarios::by_name_with("figure8", gains)?;
    spec.name = RANDOM_SCENARIO.into();
    let mut rng = Rng::new(seed, stream::SCENARIO);
    let span = (cfg.waypoints.1 - cfg.waypoints.0 + 1) as u64;
    let n = cfg.waypoints.0 + (rng.next_u64() % span) as usize;
    let h = cfg.half_box;
    let mut points: Vec<Vector2<f64>> = Vec::with_capacity(n);
    let mut attempts = 0;
    while points.len() < n {
        attempts += 1;
        if attempts > 10_000 {
            return Err(TaskError::invalid(
                "random",
                "could not place waypoints min_leg apart inside the box",
            ));
        }
        let p = Vector2::new(rng.uniform_in(-h, h), rng.uniform_in(-h, h));
        if points.last().is_none_or(|q| (p - q).norm() >= cfg.min_leg) {
            points.push(p);
        }
    }
    let speed = rng.uniform_in(cfg.speed.0, cfg.speed.1);
    let trajectory = MinSnap::with_speed(&points, speed)?;
    spec.reference = RefSpec {
        segment_times: trajectory.segment_times().to_vec(),
        waypoints: points,
    };
    let row = rng.next_u64() % 4;
    spec.env.disturbance = if row == 0 {
        DisturbanceConfig::default()
    } else {
        DisturbanceConfig::paper_run(row as u32)?
    };
    let mut dr = Rng::new(seed, stream::DOMAIN_RANDOMISATION);
    let payload = &mut spec.env.plant.payload;
    payload.mass = dr.uniform_in(cfg.payload_mass.0, cfg.payload_mass.1);
    payload.cable_leader = dr.uniform_in(cfg.cable_length.0, cfg.cable_length.1);
    payload.cable_follower = dr.uniform_in(cfg.cable_length.0, cfg.cable_length.1);
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_scenarios_follow_the_seed_and_stay_in_their_ranges() {
        let cfg = RandomScenarioConfig::default();
        let g = GainChoice::default();
        let a = random_spec(&cfg, g, 3).unwrap();
        assert_eq!(a, random_spec(&cfg, g, 3).unwrap());
        let mut distinct = 0;
        for seed in 0..20 {
            let s = random_spec(&cfg, g, seed).unwrap();
            let n = s.reference.waypoints.len();
            assert!((3..=6).contains(&n));
            assert!(s
                .reference
                .waypoints
                .iter()
                .all(|p| p.x.abs() <= 5.0 && p.y.abs() <= 5.0));
            let p = &s.env.plant.payload;
            assert!((0.4..=0.6).contains(&p.mass));
            assert!((0.15..=0.22).contains(&p.cable_leader));
            assert!((0.15..=0.22).contains(&p.cable_follower));
            let peak = s.reference.build().unwrap().peak_speed();
            assert!((0.29..=0.81).contains(&peak), "peak speed {peak}");
            if s.reference != a.reference {
                distinct += 1;
            }
        }
        assert!(distinct >= 18);
    }
}
