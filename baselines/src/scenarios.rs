//! The paper's scenarios by name: `figure8` (Simulation 1), `switch` (Simulation 2), `noise1`..
//! `noise3` (the table of disturbances and noise), `S` and `U` (the experiments' trajectories with
//! the experiment parameters, gains and leader force bounds).

use crate::error::BaselineError;
use crate::follower_control::FollowerControlConfig;
use crate::leader_control::LeaderControlConfig;
use crate::minsnap::MinSnap;
use crate::stack::CableLoopGains;
use nalgebra::Vector2;
use tandemlift_env::disturbance::DisturbanceConfig;
use tandemlift_env::scenario::Scenario;
use tandemlift_env::sensors::SensorConfig;
use tandemlift_env::PayloadParams;

/// Every scenario name `by_name` accepts.
pub const NAMES: &[&str] = &["figure8", "switch", "noise1", "noise2", "noise3", "S", "U"];

/// A reference for c2: waypoints and the duration of each segment, smoothed by minimum snap.
#[derive(Debug, Clone, PartialEq)]
pub struct RefSpec {
    pub waypoints: Vec<Vector2<f64>>,
    pub segment_times: Vec<f64>,
}

impl RefSpec {
    /// The minimum-snap trajectory through the waypoints (sec. VII-B).
    pub fn build(&self) -> Result<MinSnap, BaselineError> {
        Ok(MinSnap::new(&self.waypoints, &self.segment_times)?)
    }

    fn from_pairs(points: &[(f64, f64)], segment_times: Vec<f64>) -> Self {
        Self {
            waypoints: points.iter().map(|&(x, y)| Vector2::new(x, y)).collect(),
            segment_times,
        }
    }
}

/// The leader switches to a second reference mid-flight (Simulation 2); the follower is not told.
#[derive(Debug, Clone, PartialEq)]
pub struct SwitchSpec {
    /// Time of the switch [s].
    pub time: f64,
    /// Waypoints of the second reference after the switch point; it starts at the first
    /// reference's position at `time`.
    pub waypoints: Vec<Vector2<f64>>,
    pub segment_times: Vec<f64>,
}

/// Rates of the onboard loops, in physics steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Estimators and payload-level controllers run every `outer_steps` physics steps.
    pub outer_steps: usize,
    /// The geometric attitude controller runs every `inner_steps` physics steps.
    pub inner_steps: usize,
}

impl Default for Timing {
    /// 100 Hz estimators and payload control, 500 Hz attitude control at the 1 kHz physics.
    fn default() -> Self {
        Self {
            outer_steps: 10,
            inner_steps: 2,
        }
    }
}

/// Everything a baseline run needs.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioSpec {
    pub name: String,
    /// Plant, sensors and disturbances (overridable from a TOML file).
    pub env: Scenario,
    pub reference: RefSpec,
    pub switch: Option<SwitchSpec>,
    pub leader: LeaderControlConfig,
    pub follower: FollowerControlConfig,
    /// Flight height of the bar, z_r [m].
    pub altitude: f64,
    pub timing: Timing,
    /// Gains of the cable-force loop between the payload-level controllers and eq 53.
    pub cable_loop: CableLoopGains,
}

impl ScenarioSpec {
    /// Replaces the plant, sensors and disturbances by those of a TOML scenario file.
    pub fn load_env_file(&mut self, path: &std::path::Path) -> Result<(), BaselineError> {
        self.env = Scenario::from_file(path)?;
        Ok(())
    }
}

/// The figure-8 waypoints of Simulation 1 (c2, metres).
pub const FIGURE8_WAYPOINTS: [(f64, f64); 8] = [
    (1.0, 1.0),
    (3.0, 5.0),
    (12.0, 0.0),
    (3.0, -5.0),
    (-3.0, 5.0),
    (-12.0, 0.0),
    (-3.0, -5.0),
    (0.0, 0.0),
];

fn figure8_reference() -> RefSpec {
    RefSpec::from_pairs(&FIGURE8_WAYPOINTS, vec![16.0; 7])
}

fn simulation_spec(
    name: &str,
    sensors: SensorConfig,
    disturbance: DisturbanceConfig,
) -> ScenarioSpec {
    let mut env = Scenario::default();
    env.plant.payload = PayloadParams::simulation();
    env.sensors = sensors;
    env.disturbance = disturbance;
    ScenarioSpec {
        name: name.to_string(),
        env,
        reference: figure8_reference(),
        switch: None,
        leader: LeaderControlConfig::simulation(),
        follower: FollowerControlConfig::simulation(),
        altitude: 1.0,
        timing: Timing::default(),
        cable_loop: CableLoopGains::default(),
    }
}

fn experiment_spec(name: &str, reference: RefSpec) -> ScenarioSpec {
    let mut env = Scenario::default();
    env.plant.payload = PayloadParams::experiment();
    env.sensors = SensorConfig::paper();
    ScenarioSpec {
        name: name.to_string(),
        env,
        reference,
        switch: None,
        leader: LeaderControlConfig::experiment(),
        follower: FollowerControlConfig::experiment(),
        altitude: 1.0,
        timing: Timing::default(),
        cable_loop: CableLoopGains::default(),
    }
}

/// A named scenario.
pub fn by_name(name: &str) -> Result<ScenarioSpec, BaselineError> {
    let spec = match name {
        "figure8" => simulation_spec(name, SensorConfig::paper(), DisturbanceConfig::default()),
        "switch" => {
            let mut s = simulation_spec(name, SensorConfig::paper(), DisturbanceConfig::default());
            // The first reference is the figure-8; at 40 s, in its third segment, the leader turns
            // away to a second route the follower never learns of.
            s.switch = Some(SwitchSpec {
                time: 40.0,
                waypoints: vec![
                    Vector2::new(4.0, -10.0),
                    Vector2::new(-4.0, -6.0),
                    Vector2::new(-2.0, 2.0),
                ],
                segment_times: vec![16.0, 16.0, 16.0],
            });
            s
        }
        "noise1" | "noise2" | "noise3" => {
            let run = name[5..].parse::<u32>().unwrap_or(1);
            simulation_spec(
                name,
                SensorConfig::paper(),
                DisturbanceConfig::paper_run(run)?,
            )
        }
        "S" => experiment_spec(
            name,
            RefSpec::from_pairs(
                &[(-1.20, 0.90), (-0.80, 0.85), (0.00, 0.15), (0.40, 0.10)],
                vec![5.0, 6.0, 5.0],
            ),
        ),
        "U" => experiment_spec(
            name,
            RefSpec::from_pairs(
                &[(-1.20, 0.90), (-0.40, 0.90), (-0.15, 0.45), (-0.35, 0.45)],
                vec![7.0, 5.0, 3.0],
            ),
        ),
        other => {
            return Err(BaselineError::UnknownScenario(format!(
                "unknown scenario `{other}` (known: {})",
                NAMES.join(", ")
            )))
        }
    };
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_name_builds() {
        for name in NAMES {
            let s = by_name(name).unwrap();
            s.env.validate().unwrap();
            s.reference.build().unwrap();
        }
        assert!(by_name("figure9")
            .unwrap_err()
            .to_string()
            .contains("figure9"));
    }

    #[test]
    fn noise_rows_carry_the_papers_variances() {
        let s = by_name("noise2").unwrap();
        assert_eq!(s.env.disturbance.leader_force.variance, 1.5);
        assert_eq!(s.env.disturbance.follower_force.variance, 0.5);
    }
}
