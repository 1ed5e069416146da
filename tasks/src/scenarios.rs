//! The paper's scenarios by name: `figure8` (Simulation 1), `switch` (Simulation 2), `noise1`..
//! `noise3` (the table of disturbances and noise), `S` and `U` (the experiments' trajectories with
//! the experiment parameters, gains and leader force bounds); and two planning scenarios (sec. VII):
//! `obstacles` (the leader's reference is planned around the static obstacles of a map by hybrid
//! A* and smoothed by minimum snap) and `popup` (the same, and an obstacle appears across the path
//! in flight; the leader detects it, replans and switches reference; the follower is not told).

use crate::error::TaskError;
use nalgebra::Vector2;
use std::sync::Arc;
use tandemlift_baselines::follower_control::FollowerControlConfig;
use tandemlift_baselines::gains::{GainChoice, GainSet};
use tandemlift_baselines::leader_control::{ForceBounds, LeaderControlConfig};
use tandemlift_baselines::minsnap::MinSnap;
use tandemlift_baselines::planning::PlanError;
use tandemlift_baselines::planning::{map::MapError, OccupancyMap};
use tandemlift_baselines::planning::{PlanningSpec, Pose, RoutePlanner};
use tandemlift_baselines::stack::StackTuning;
use tandemlift_env::disturbance::DisturbanceConfig;
use tandemlift_env::scenario::Scenario;
use tandemlift_env::sensors::SensorConfig;
use tandemlift_env::{PayloadParams, QuadParams};

/// Every scenario name `by_name` accepts.
pub const NAMES: &[&str] = &[
    "figure8",
    "switch",
    "noise1",
    "noise2",
    "noise3",
    "S",
    "U",
    "obstacles",
    "popup",
];

/// A reference for c2: waypoints and the duration of each segment, smoothed by minimum snap.
#[derive(Debug, Clone, PartialEq)]
pub struct RefSpec {
    pub waypoints: Vec<Vector2<f64>>,
    pub segment_times: Vec<f64>,
}

impl RefSpec {
    /// The minimum-snap trajectory through the waypoints (sec. VII-B).
    pub fn build(&self) -> Result<MinSnap, TaskError> {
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
    /// The stacks' tuning beyond the paper's gains (cable loop, attitude loop, UKFs).
    pub tuning: StackTuning,
    /// Obstacles, start and goal of a planning scenario (sec. VII). With a world, the closed loop
    /// plans the leader's first reference itself from `world.start` to `world.goal` (so that a
    /// payload loaded from a scenario file is planned for), `reference` holds that plan for the
    /// default parameters, and `switch` is ignored.
    pub world: Option<ObstacleWorld>,
}

impl ScenarioSpec {
    fn with_gains(mut self, set: GainSet) -> Self {
        self.leader.gains = set.leader;
        self.follower.gains = set.follower;
        self.tuning = set.tuning;
        self
    }

    /// Replaces the plant, sensors and disturbances by those of a TOML scenario file.
    pub fn load_env_file(&mut self, path: &std::path::Path) -> Result<(), TaskError> {
        self.env = Scenario::from_file(path)?;
        Ok(())
    }
}

/// An obstacle that appears in flight: from `time` on, the axis-aligned box [min, max] is occupied
/// in the true world. The leader learns of it when it is within its sensing range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PopupObstacle {
    /// When it appears [s].
    pub time: f64,
    /// Lower-left corner [m].
    pub min: Vector2<f64>,
    /// Upper-right corner [m].
    pub max: Vector2<f64>,
}

/// The obstacle world of a planning scenario: the map the leader owns, where it starts and must
/// go, and the obstacles that appear in flight.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleWorld {
    /// Static occupancy (shared: specs are cloned per episode).
    pub map: Arc<OccupancyMap>,
    /// Start pose of c2 (bar heading); the plant is set down there.
    pub start: Pose,
    /// Goal pose of c2.
    pub goal: Pose,
    pub popups: Vec<PopupObstacle>,
    /// The leader detects a popped-up obstacle once its estimate of c2 is within this distance
    /// of the obstacle's box [m]; `None`: at once when it appears.
    pub sensing_range: Option<f64>,
    /// Whether the leader replans when a detected obstacle blocks its reference (off: a test of
    /// the collision check).
    pub replan: bool,
    /// The run is flown this long past the reference's end so that c2 can reach the goal [s]. Short:
    /// the baseline does not hold a point at rest (measured on `obstacles`, 10 s instead of 5 s
    /// lets seeds drift off by several metres or diverge).
    pub settle_time: f64,
    /// c2 within this distance of the goal at some instant after the leader's reference has
    /// arrived counts as reaching it [m]. The baseline does not come to rest on a point: its
    /// follower keeps pushing and pulling, and c2 circles the goal by up to a metre.
    pub goal_tolerance: f64,
    pub planning: PlanningSpec,
}

impl ObstacleWorld {
    /// Every field finite and in range, start and goal inside the map.
    pub fn validate(&self) -> Result<(), TaskError> {
        self.planning.validate()?;
        for (name, p) in [("start", self.start), ("goal", self.goal)] {
            if !(p.x.is_finite() && p.y.is_finite() && p.theta.is_finite()) {
                return Err(invalid(&format!("world.{name}"), "must be finite".into()));
            }
            if self.map.cell_of(p.x, p.y).is_none() {
                return Err(invalid(
                    &format!("world.{name}"),
                    format!("({}, {}) is outside the map", p.x, p.y),
                ));
            }
        }
        for (k, o) in self.popups.iter().enumerate() {
            let finite = [o.time, o.min.x, o.min.y, o.max.x, o.max.y]
                .iter()
                .all(|v| v.is_finite());
            if !finite || o.time < 0.0 || o.max.x < o.min.x || o.max.y < o.min.y {
                return Err(invalid(
                    &format!("world.popups[{k}]"),
                    "needs a finite time >= 0 and min <= max".into(),
                ));
            }
        }
        if let Some(r) = self.sensing_range {
            if !(r.is_finite() && r > 0.0) {
                return Err(invalid(
                    "world.sensing_range",
                    format!("must be finite and > 0, got {r}"),
                ));
            }
        }
        for (name, v) in [
            ("settle_time", self.settle_time),
            ("goal_tolerance", self.goal_tolerance),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(invalid(
                    &format!("world.{name}"),
                    format!("must be finite and >= 0, got {v}"),
                ));
            }
        }
        Ok(())
    }

    /// The leader's route planner on this world's static map (the map it is given before
    /// take-off) for this payload and leader quadrotor.
    pub fn route_planner(
        &self,
        payload: &PayloadParams,
        leader: &QuadParams,
        bounds: Option<ForceBounds>,
    ) -> Result<RoutePlanner, TaskError> {
        Ok(RoutePlanner::new(
            (*self.map).clone(),
            self.goal,
            self.planning,
            payload,
            leader,
            bounds,
        )?)
    }
}

fn invalid(field: &str, reason: String) -> TaskError {
    TaskError::Invalid {
        field: field.to_string(),
        reason,
    }
}

/// The static map of the planning scenarios, `tasks/maps/obstacles38.txt`: 38 m x 20 m at 0.2 m/cell, a
/// 4 m x 6 m block in the middle of the way (x 11-15 m, y 7-13 m) and two gates of wall stubs from
/// the edges (x 5-7 m leaving y 4-16 m open, x 20-22 m leaving y 3-17 m open). Compiled
/// in so that the scenarios work from any directory. The gaps are wide because the map was drawn
/// for the baseline with the paper's gains, whose c2 sideslips by up to a metre or more in turns.
const OBSTACLES38_TXT: &str = include_str!("../maps/obstacles38.txt");

/// Resolution of `tasks/maps/obstacles38.txt` [m/cell].
pub const OBSTACLES38_RESOLUTION: f64 = 0.2;

fn obstacles38() -> Result<OccupancyMap, MapError> {
    OccupancyMap::from_text_grid(OBSTACLES38_TXT, OBSTACLES38_RESOLUTION, Vector2::zeros())
}

/// The `obstacles` / `popup` world: simulation payload, start (2.5 m, 10 m) heading east at the
/// block's height, goal (33 m, 10 m) heading east, so the path swings round the block and through
/// both gates; peak speed 1 m/s, turning radius at least 3 m, footprint margin 1 m, goal tolerance
/// one bar length. The speed is the figure-8's: measured on this map with the paper's gains, the
/// baseline tracks worse at 0.5 m/s (the leader's kinematic controller, eq 44, gets little
/// authority from a slow reference and c2 sideslips by 2-3 m) than at 1 m/s (1.3-1.9 m at most).
fn bench_world() -> Result<ObstacleWorld, TaskError> {
    Ok(ObstacleWorld {
        map: Arc::new(obstacles38().map_err(PlanError::from)?),
        start: Pose::new(2.5, 10.0, 0.0),
        goal: Pose::new(33.0, 10.0, 0.0),
        popups: Vec::new(),
        sensing_range: None,
        replan: true,
        settle_time: 5.0,
        goal_tolerance: 1.0,
        planning: PlanningSpec {
            v_max: 1.0,
            waypoint_spacing: 1.5,
            bounds: ForceBounds::experiment(),
            min_radius: 3.0,
            margin: 1.0,
            propeller_radius: 0.1,
            bar_radius: 0.02,
        },
    })
}

fn planning_spec(
    name: &str,
    world: ObstacleWorld,
    gains: GainChoice,
) -> Result<ScenarioSpec, TaskError> {
    world.validate()?;
    let mut spec = simulation_spec(
        name,
        SensorConfig::paper(),
        DisturbanceConfig::default(),
        gains,
    );
    let planner = world.route_planner(
        &spec.env.plant.payload,
        &spec.env.plant.leader,
        spec.leader.bounds,
    )?;
    let plan = planner.plan(world.start)?;
    spec.reference = RefSpec {
        waypoints: plan.reference.minsnap.waypoints().to_vec(),
        segment_times: plan.reference.minsnap.segment_times().to_vec(),
    };
    spec.world = Some(world);
    Ok(spec)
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
    gains: GainChoice,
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
        tuning: StackTuning::default(),
        world: None,
    }
    .with_gains(GainSet::simulation(gains))
}

fn experiment_spec(name: &str, reference: RefSpec, gains: GainChoice) -> ScenarioSpec {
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
        tuning: StackTuning::default(),
        world: None,
    }
    .with_gains(GainSet::experiment(gains))
}

/// A named scenario, flown with the default ([`GainChoice::Tuned`]) gains.
pub fn by_name(name: &str) -> Result<ScenarioSpec, TaskError> {
    by_name_with(name, GainChoice::default())
}

/// A named scenario flown with the gain set `gains`.
pub fn by_name_with(name: &str, gains: GainChoice) -> Result<ScenarioSpec, TaskError> {
    let spec = match name {
        "figure8" => simulation_spec(
            name,
            SensorConfig::paper(),
            DisturbanceConfig::default(),
            gains,
        ),
        "switch" => {
            let mut s = simulation_spec(
                name,
                SensorConfig::paper(),
                DisturbanceConfig::default(),
                gains,
            );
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
                gains,
            )
        }
        "S" => experiment_spec(
            name,
            RefSpec::from_pairs(
                &[(-1.20, 0.90), (-0.80, 0.85), (0.00, 0.15), (0.40, 0.10)],
                vec![5.0, 6.0, 5.0],
            ),
            gains,
        ),
        "obstacles" => planning_spec(name, bench_world()?, gains)?,
        "popup" => {
            let mut world = bench_world()?;
            // Across the last straight (the first plan passes y = 12.1 m there), 3 m beyond the second
            // gate; it appears at 18 s, when c2 is about 9 m before it, and the leader sees it
            // from 10 m, so at once. Measured over seeds 0-7 with the paper's gains: a 6 m range
            // (detection ~6 m ahead, the replanned reference starting at rest there) lets 2 of
            // 8 seeds slide into it.
            world.popups = vec![PopupObstacle {
                time: 18.0,
                min: Vector2::new(25.0, 10.5),
                max: Vector2::new(26.4, 13.7),
            }];
            world.sensing_range = Some(10.0);
            planning_spec(name, world, gains)?
        }
        "U" => experiment_spec(
            name,
            RefSpec::from_pairs(
                &[(-1.20, 0.90), (-0.40, 0.90), (-0.15, 0.45), (-0.35, 0.45)],
                vec![7.0, 5.0, 3.0],
            ),
            gains,
        ),
        other => {
            return Err(TaskError::UnknownScenario(format!(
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
    fn planning_worlds_validate() {
        let mut s = by_name("popup").unwrap();
        let w = s.world.as_mut().unwrap();
        assert_eq!(w.popups.len(), 1);
        w.popups[0].max.x = w.popups[0].min.x - 1.0;
        assert!(w.validate().unwrap_err().to_string().contains("popups[0]"));
        let mut w = by_name("obstacles").unwrap().world.unwrap();
        w.start = Pose::new(-5.0, 1.0, 0.0);
        assert!(w
            .validate()
            .unwrap_err()
            .to_string()
            .contains("outside the map"));
    }

    #[test]
    fn noise_rows_carry_the_papers_variances() {
        let s = by_name("noise2").unwrap();
        assert_eq!(s.env.disturbance.leader_force.variance, 1.5);
        assert_eq!(s.env.disturbance.follower_force.variance, 0.5);
    }
}
