//! What a Task is: the World (plant, sensors, disturbances), the reference of c2 and its
//! in-flight switch, the stacks' configurations and gains, the loop rates, how long a run lasts
//! and what ends it, and for planning Tasks the obstacle map. Tasks are TOML files
//! ([`mod@file`]); the named ones are compiled in ([`named`]); `catalogue` holds the paper's
//! configurations of the baseline they start from.

mod catalogue;
pub mod extends;
pub mod file;
pub mod limits;
pub mod named;

pub use named::{by_name, by_name_with, description, from_file, is_path, NAMES};

use crate::error::TaskError;
use nalgebra::Vector2;
use std::sync::Arc;
use tandemlift_baselines::follower_control::FollowerControlConfig;
use tandemlift_baselines::gain_rule::KnownSystem;
use tandemlift_baselines::gains::GainSet;
use tandemlift_baselines::leader_control::{ForceBounds, LeaderControlConfig};
use tandemlift_baselines::minsnap::MinSnap;
use tandemlift_baselines::planning::OccupancyMap;
use tandemlift_baselines::planning::{PlanningSpec, Pose, RoutePlanner};
use tandemlift_baselines::stack::StackTuning;
use tandemlift_env::world::World;
use tandemlift_env::{PayloadParams, QuadParams};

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
}

/// The leader switches to a second reference mid-flight (Simulation 2); the follower is not told.
#[derive(Debug, Clone, PartialEq)]
pub struct SwitchSpec {
    /// Time of the switch \[s\].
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

/// The Task layer: what is flown in a [`World`] and how it is scored (the `[task]` table of a
/// task file, read by [`mod@file`]); everything a baseline run needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    pub name: String,
    /// The World it is flown in: plant, sensors and disturbances (the world tables of its file).
    pub world: World,
    pub reference: RefSpec,
    pub switch: Option<SwitchSpec>,
    pub leader: LeaderControlConfig,
    pub follower: FollowerControlConfig,
    /// Flight height of the bar, z_r \[m\].
    pub altitude: f64,
    pub timing: Timing,
    /// The stacks' tuning beyond the paper's gains (cable loop, attitude loop, UKFs).
    pub tuning: StackTuning,
    /// The known system the gains above were tuned for. When set, the closed loop carries
    /// them to the plant it flies by the gain rule (`tandemlift_baselines::gain_rule`), as it
    /// gives the stacks' models that plant's parameters; `None` flies them as they are.
    pub gains_tuned_for: Option<KnownSystem>,
    /// The obstacle map, start and goal of a planning Task (sec. VII; the file's `[task.world]`).
    /// With obstacles, the closed loop plans the leader's first reference itself from
    /// `obstacles.start` to `obstacles.goal` (so that a payload loaded from a world file is
    /// planned for), `reference` holds that plan for the default parameters, and `switch` is
    /// ignored.
    pub obstacles: Option<ObstacleMap>,
    /// The run is flown this long past the reference's end \[s\] (with obstacles, on top of their
    /// `settle_time`).
    pub hold: f64,
    /// The run ends at this time at the latest \[s\].
    pub max_duration: Option<f64>,
    /// What ends a run as failed.
    pub limits: FailureLimits,
}

impl Task {
    pub(crate) fn with_gains(mut self, set: GainSet) -> Self {
        self.leader.gains = set.leader;
        self.follower.gains = set.follower;
        self.tuning = set.tuning;
        self
    }

    /// Replaces the World by that of a world file (plant, sensors and disturbances).
    pub fn load_world_file(&mut self, path: &std::path::Path) -> Result<(), TaskError> {
        self.world = World::from_file(path)?;
        Ok(())
    }
}

/// Limits past which a run is ended as failed: task data (`[task.episode]`), checked by the
/// closed loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FailureLimits {
    /// Distance of c2 from its reference \[m\].
    pub max_tracking_error: f64,
    /// Time a cable may stay slack without interruption \[s\].
    pub max_slack_time: f64,
    /// Tilt of a UAV's thrust axis from vertical \[rad\].
    pub max_tilt: f64,
}

impl Default for FailureLimits {
    fn default() -> Self {
        Self {
            max_tracking_error: 5.0,
            max_slack_time: 0.5,
            max_tilt: 60f64.to_radians(),
        }
    }
}

/// An obstacle that appears in flight: from `time` on, the axis-aligned box [min, max] is occupied
/// in the true obstacle map. The leader learns of it when it is within its sensing range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PopupObstacle {
    /// When it appears \[s\].
    pub time: f64,
    /// Lower-left corner \[m\].
    pub min: Vector2<f64>,
    /// Upper-right corner \[m\].
    pub max: Vector2<f64>,
}

/// The obstacle map of a planning Task: the map the leader owns, where it starts and must
/// go, and the obstacles that appear in flight.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleMap {
    /// Static occupancy (shared: Tasks are cloned per episode).
    pub map: Arc<OccupancyMap>,
    /// Start pose of c2 (bar heading); the plant is set down there.
    pub start: Pose,
    /// Goal pose of c2.
    pub goal: Pose,
    pub popups: Vec<PopupObstacle>,
    /// The leader detects a popped-up obstacle once its estimate of c2 is within this distance
    /// of the obstacle's box \[m\]; `None`: at once when it appears.
    pub sensing_range: Option<f64>,
    /// Whether the leader replans when a detected obstacle blocks its reference (off: a test of
    /// the collision check).
    pub replan: bool,
    /// The run is flown this long past the reference's end so that c2 can reach the goal \[s\]; kept
    /// short because the baseline does not hold a point at rest (`docs/PLANNING_SCENARIOS.md`).
    pub settle_time: f64,
    /// c2 within this distance of the goal at some instant after the leader's reference has
    /// arrived counts as reaching it \[m\]. The baseline does not come to rest on a point: its
    /// follower keeps pushing and pulling, and c2 circles the goal by up to a metre.
    pub goal_tolerance: f64,
    pub planning: PlanningSpec,
}

impl ObstacleMap {
    /// Every field in the range the task-file reader holds it to (`limits`, keys named as in a
    /// file), start and goal inside the map, each popup's `min <= max`: a map built in code
    /// meets the same bounds as one read from a file.
    pub fn validate(&self) -> Result<(), TaskError> {
        self.planning.validate()?;
        let check = |key: &str, range: limits::Range, v: f64| match limits::outside(range, v) {
            Some(why) => Err(invalid(&format!("task.world.{key}"), why)),
            None => Ok(()),
        };
        for (name, p) in [("start", self.start), ("goal", self.goal)] {
            check(name, limits::COORDINATE, p.x)?;
            check(name, limits::COORDINATE, p.y)?;
            check(name, limits::ANGLE, p.theta)?;
            if self.map.cell_of(p.x, p.y).is_none() {
                return Err(invalid(
                    &format!("task.world.{name}"),
                    format!("({}, {}) is outside the map", p.x, p.y),
                ));
            }
        }
        if self.popups.len() > limits::MAX_POPUPS {
            return Err(invalid(
                "task.world.popups",
                format!(
                    "has {} popups, more than the bound of {}",
                    self.popups.len(),
                    limits::MAX_POPUPS
                ),
            ));
        }
        for (k, o) in self.popups.iter().enumerate() {
            check(&format!("popups[{k}].time"), limits::EVENT_TIME, o.time)?;
            for v in [o.min.x, o.min.y, o.max.x, o.max.y] {
                check(&format!("popups[{k}]"), limits::COORDINATE, v)?;
            }
            if o.max.x < o.min.x || o.max.y < o.min.y {
                return Err(invalid(
                    &format!("task.world.popups[{k}]"),
                    "needs min <= max".into(),
                ));
            }
        }
        if let Some(r) = self.sensing_range {
            check("sensing_range", limits::LENGTH, r)?;
        }
        check("settle_time", limits::EVENT_TIME, self.settle_time)?;
        check("goal_tolerance", limits::CLEARANCE, self.goal_tolerance)
    }

    /// The leader's route planner on this map's static occupancy (what it is given before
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
