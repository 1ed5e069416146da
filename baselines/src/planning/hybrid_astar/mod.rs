//! Hybrid A* for the payload's point c2 (paper sec. VII-A, after Petereit et al. 2012 and Dolgov
//! et al. 2010), with Dubins curves ([`super::dubins`]) as its analytic expansion and the
//! hand-over of the path to the minimum-snap generator (sec. VII-B, eqs 73-74).
//!
//! Model: under Assumption 3 c2 has no transverse velocity, so it moves like the rear axle of a
//! car whose front axle is c1: a unicycle x' = v cos th, y' = v sin th, th' = v kappa, driven
//! forward only (the leader tows the payload). Paths are chains of arcs of constant curvature
//! |kappa| <= 1 / R_min of one fixed length, the motion primitives.
//!
//! - [`search`]: the search over continuous states and its [`Path`];
//! - [`heuristic`]: the holonomic-with-obstacles half of its heuristic;
//! - [`smoothing`]: waypoints of the path, the minimum-snap reference through them and its
//!   clearance check.
//!
//! This module holds the planner itself: its settings, its map and footprint.

pub mod heuristic;
pub mod search;
pub mod smoothing;

pub use heuristic::HeuristicGrid;
pub use search::Path;
pub use smoothing::PlannedReference;

use super::footprint::Footprint;
use super::map::{DistanceField, OccupancyMap};
use super::{PlanError, Pose};
use crate::check::{fields, InvalidParameter};
use nalgebra::Vector2;

/// Tuning of the search. [`PlannerConfig::for_radius`] gives workable defaults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlannerConfig {
    /// Minimum turning radius of c2 \[m\] (see [`super::turning::min_turning_radius`]).
    pub r_min: f64,
    /// Arc length of one motion primitive \[m\]; at least sqrt(2) `xy_cell` so successors leave
    /// their parent's cell.
    pub step: f64,
    /// Curvatures per side: the primitives use kappa_max * k / n for k in -n..=n.
    pub curvature_steps: usize,
    /// Closed-set cell size in x and y \[m\].
    pub xy_cell: f64,
    /// Closed-set heading bins over a full turn.
    pub heading_bins: usize,
    /// A popped state within this distance of the goal position \[m\]...
    pub goal_tolerance: f64,
    /// ...and within this heading error \[rad\] is accepted as the goal.
    pub heading_tolerance: f64,
    /// Expansions after which the search gives up with [`PlanError::NodeBudgetExhausted`].
    pub max_expansions: usize,
    /// Cell size of the coarse grid of the holonomic heuristic \[m\] (at least the map's).
    pub heuristic_cell: f64,
    /// Within this distance of the goal the Dubins expansion is tried at every expansion \[m\].
    pub analytic_range: f64,
    /// Farther away it is tried every this many expansions.
    pub analytic_every: usize,
    /// Extra cost per metre of a turning primitive, times |kappa| / kappa_max.
    pub turn_penalty: f64,
    /// Extra cost per metre for changing curvature, times |kappa - kappa_parent| / kappa_max.
    pub switch_penalty: f64,
    /// Extra clearance \[m\] the search demands beyond the footprint's margin, so that the
    /// minimum-snap smoothing, which cuts corners, keeps the margin. Reduced automatically when
    /// the start or goal is closer to an obstacle than that.
    pub smoothing_allowance: f64,
    /// Weight on the heuristic (1 = A*; larger trades path length for speed). The default 1.5
    /// cut expansions 4-30x on the example maps for paths at most 2 % longer.
    pub heuristic_weight: f64,
}

impl PlannerConfig {
    /// Defaults for a turning radius `r_min`.
    pub fn for_radius(r_min: f64) -> Self {
        Self {
            r_min,
            step: 0.5,
            curvature_steps: 2,
            xy_cell: 0.25,
            heading_bins: 72,
            goal_tolerance: 0.25,
            heading_tolerance: 0.15,
            max_expansions: 20_000,
            heuristic_cell: 0.2,
            analytic_range: 4.0 * r_min + 2.0,
            analytic_every: 5,
            turn_penalty: 0.05,
            switch_penalty: 0.1,
            smoothing_allowance: 0.1,
            heuristic_weight: 1.5,
        }
    }

    /// Every field finite and in range.
    pub fn validate(&self) -> Result<(), PlanError> {
        PlanError::positive(fields!(self, r_min, step, xy_cell))?;
        PlanError::positive(fields!(self, goal_tolerance, heading_tolerance))?;
        PlanError::positive(fields!(self, heuristic_cell, heuristic_weight))?;
        if self.step < std::f64::consts::SQRT_2 * self.xy_cell {
            return Err(PlanError::InvalidParameter {
                name: "step",
                value: self.step,
                reason: "must be at least sqrt(2) * xy_cell so successors leave the parent's cell",
            });
        }
        PlanError::non_negative(fields!(
            self,
            analytic_range,
            turn_penalty,
            switch_penalty,
            smoothing_allowance
        ))?;
        for &(name, v) in fields!(
            self,
            curvature_steps,
            heading_bins,
            max_expansions,
            analytic_every
        ) {
            if v == 0 {
                return Err(PlanError::invalid(name, 0.0, "must be >= 1"));
            }
        }
        Ok(())
    }
}

/// The planner: a map, its distance field, the footprint and the search settings.
#[derive(Debug, Clone)]
pub struct HybridAStar {
    map: OccupancyMap,
    field: DistanceField,
    footprint: Footprint,
    config: PlannerConfig,
}

impl HybridAStar {
    /// Builds the planner; computes the distance transform of `map`.
    pub fn new(
        map: OccupancyMap,
        footprint: Footprint,
        config: PlannerConfig,
    ) -> Result<Self, PlanError> {
        config.validate()?;
        let footprint = Footprint::new(
            footprint.bar_length,
            footprint.uav_radius,
            footprint.bar_radius,
            footprint.margin,
        )?;
        let field = map.distance_field();
        Ok(Self {
            map,
            field,
            footprint,
            config,
        })
    }

    pub fn map(&self) -> &OccupancyMap {
        &self.map
    }
    pub fn field(&self) -> &DistanceField {
        &self.field
    }
    pub fn footprint(&self) -> &Footprint {
        &self.footprint
    }
    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    /// Adds a box obstacle (one that appears mid-flight) and refreshes the distance field.
    pub fn add_box(&mut self, min: Vector2<f64>, max: Vector2<f64>) -> Result<(), PlanError> {
        self.map.add_box(min, max)?;
        self.field = self.map.distance_field();
        Ok(())
    }

    /// Adds a disc obstacle and refreshes the distance field.
    pub fn add_disc(&mut self, center: Vector2<f64>, radius: f64) -> Result<(), PlanError> {
        self.map.add_disc(center, radius)?;
        self.field = self.map.distance_field();
        Ok(())
    }

    /// Whether the footprint at `pose` is clear.
    pub fn is_clear(&self, pose: &Pose) -> bool {
        self.footprint.is_clear(&self.field, pose)
    }

    /// Index of the first pose of `path` in collision with the current map, if any (e.g. after
    /// [`HybridAStar::add_box`], to decide whether to replan).
    pub fn first_collision(&self, path: &Path) -> Option<usize> {
        path.poses.iter().position(|p| !self.is_clear(p))
    }
}

/// What the planner tests of [`heuristic`], [`search`] and [`smoothing`] share.
#[cfg(test)]
mod test_support {
    use super::super::dubins::angle_diff;
    use super::super::turning::min_turning_radius;
    use super::*;
    use crate::leader_control::ForceBounds;
    use tandemlift_env::params::PayloadParams;
    use tandemlift_env::params::QuadParams;

    pub(super) const MAZE_PATH: &str = include_str!("../../../maps/maze_path.txt");
    pub(super) const MAZE_BLOCKED: &str = include_str!("../../../maps/maze_blocked.txt");
    pub(super) const BENCH: &[u8] = include_bytes!("../../../maps/bench20.pgm");

    pub(super) fn sim_footprint() -> Footprint {
        Footprint::from_params(
            &PayloadParams::simulation(),
            &QuadParams::rotors_hummingbird(),
            &ForceBounds::experiment(),
            0.1,
            0.02,
            0.1,
        )
        .unwrap()
    }

    pub(super) fn planner(map: OccupancyMap, v_max: f64) -> HybridAStar {
        let r = min_turning_radius(
            &PayloadParams::simulation(),
            &ForceBounds::experiment(),
            v_max,
        )
        .unwrap();
        HybridAStar::new(map, sim_footprint(), PlannerConfig::for_radius(r)).unwrap()
    }

    pub(super) fn maze(text: &str) -> OccupancyMap {
        OccupancyMap::from_text_grid(text, 0.25, Vector2::zeros()).unwrap()
    }

    /// Checks a path against the physics it must respect: curvature from positions, forward
    /// motion, clearance of every dense pose, and the end points.
    pub(super) fn check_path(pl: &HybridAStar, path: &Path, start: &Pose, goal: &Pose) {
        let r = pl.config().r_min;
        let kmax = path.max_curvature();
        assert!(
            kmax <= 1.0 / r * 1.02 + 1e-9,
            "curvature {kmax} > 1/R_min = {}",
            1.0 / r
        );
        for w in path.poses.windows(2) {
            let (dx, dy) = (w[1].x - w[0].x, w[1].y - w[0].y);
            // c2 moves along its heading (no transverse velocity, forward only).
            let along = dx * w[0].theta.cos() + dy * w[0].theta.sin();
            let across = -dx * w[0].theta.sin() + dy * w[0].theta.cos();
            assert!(along > 0.0 && across.abs() <= 0.6 * along * along / r + 1e-12);
        }
        for p in &path.poses {
            let s = pl.footprint().slack(pl.field(), p);
            assert!(s > 0.0, "pose {p:?} has slack {s}");
        }
        let first = path.poses[0];
        assert_eq!(first, *start);
        let last = path.poses[path.poses.len() - 1];
        assert!((last.x - goal.x).hypot(last.y - goal.y) <= pl.config().goal_tolerance + 1e-9);
        assert!(angle_diff(last.theta, goal.theta).abs() <= pl.config().heading_tolerance + 1e-9);
    }
}
