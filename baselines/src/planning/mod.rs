//! Motion planning for the leader-follower system (paper sec. VII): hybrid A* over an occupancy
//! bitmap (sec. VII-A, after Petereit et al. 2012 / Dolgov et al. 2010) gives a path of c2; its
//! thinned waypoints feed the minimum-snap generator of sec. VII-B ([`crate::minsnap::MinSnap`]).
//!
//! - [`map`]: occupancy maps (PGM, text grids), obstacles added at run time, the exact Euclidean
//!   distance transform;
//! - [`footprint`]: the bar and both UAVs around a pose of c2, checked against the distance field;
//! - [`turning`]: the minimum turning radius from the force bounds;
//! - [`dubins`]: Dubins curves;
//! - [`hybrid_astar`]: the planner and the hand-over of its path to minimum snap;
//! - [`route`]: the leader's route: planning problem, plan, minimum-snap re-timing.

pub mod dubins;
pub mod footprint;
pub mod hybrid_astar;
pub mod map;
pub mod route;
pub mod turning;

pub use dubins::dubins_shortest;
pub use footprint::Footprint;
pub use hybrid_astar::{HybridAStar, Path, PlannedReference, PlannerConfig};
pub use map::{DistanceField, MapError, OccupancyMap};
pub use route::{retime, Plan, PlanRecord, PlanningSpec, RoutePlanner};
pub use turning::min_turning_radius;

use crate::check::InvalidParameter;
use serde::Serialize;
use thiserror::Error;

/// Gravity [m/s^2] (ARCHITECTURE.md conventions).
pub(crate) const GRAVITY: f64 = 9.81;

/// A planar pose of c2: position \[m\] and bar heading theta \[rad\] (yaw of x^B, c2 -> c1).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

impl Pose {
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }
}

/// Why planning failed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlanError {
    #[error("map: {0}")]
    Map(#[from] MapError),
    #[error("planner parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// A field of the planning problem out of range: an invalid argument, which the crate's
    /// `BaselineError` reports as its `Invalid`.
    #[error("invalid argument `{field}`: {reason}")]
    InvalidSpec { field: String, reason: String },
    #[error("force bounds: {0}")]
    InvalidBounds(String),
    #[error("start pose ({x}, {y}, {theta}) is in collision (or off the map)")]
    StartInCollision { x: f64, y: f64, theta: f64 },
    #[error("goal pose ({x}, {y}, {theta}) is in collision (or off the map)")]
    GoalInCollision { x: f64, y: f64, theta: f64 },
    #[error("the goal is unreachable: {reason}")]
    Unreachable {
        reason: &'static str,
        expanded: usize,
    },
    #[error("node budget exhausted after {expanded} expansions without reaching the goal")]
    NodeBudgetExhausted { expanded: usize },
    #[error("minimum-snap reference: {0}")]
    MinSnap(#[from] crate::minsnap::MinSnapError),
    #[error(
        "the smoothed reference still collides at t = {t:.3} s, ({x:.3}, {y:.3}) after {attempts} \
         refinements"
    )]
    ReferenceCollides {
        t: f64,
        x: f64,
        y: f64,
        attempts: usize,
    },
}

impl InvalidParameter for PlanError {
    fn invalid(name: &'static str, value: f64, reason: &'static str) -> Self {
        Self::InvalidParameter {
            name,
            value,
            reason,
        }
    }
}
