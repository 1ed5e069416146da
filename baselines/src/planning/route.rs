//! The leader's route (sec. VII): hybrid A* from a pose of c2 to the goal on the leader's own map,
//! then the clearance-checked minimum-snap reference through the path's waypoints. The leader
//! stack plans its first reference with it and replans when an obstacle it detects blocks the
//! rest of its reference ([`crate::stack::leader`]).

use super::{
    min_turning_radius, Footprint, HybridAStar, OccupancyMap, Path, PlanError, PlannedReference,
    PlannerConfig, Pose,
};
use crate::leader_control::ForceBounds;
use crate::minsnap::{MinSnap, MinSnapError};
use crate::reference::Reference;
use nalgebra::Vector2;
use serde::Serialize;
use tandemlift_env::{PayloadParams, QuadParams};

/// How the leader plans (sec. VII-A hybrid A*, VII-B minimum snap).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanningSpec {
    /// Peak speed of the minimum-snap reference [m/s].
    pub v_max: f64,
    /// Arc length between the waypoints handed to minimum snap \[m\].
    pub waypoint_spacing: f64,
    /// Force budget for the turning radius and the cable lean of the footprint: the leader
    /// controller's bounds if it has them, otherwise these (the simulation gains run unclipped).
    pub bounds: ForceBounds,
    /// Floor on the turning radius \[m\], above [`min_turning_radius`] when that is smaller: the
    /// follower's impedance law estimates the curvature from its own path, and wide turns keep
    /// the baseline's sideslip small.
    pub min_radius: f64,
    /// Safety margin of the planning footprint beyond the rotor discs and the cable lean \[m\]: it
    /// must cover the baseline's tracking error (sideslip of c2 of a few decimetres).
    pub margin: f64,
    /// Propeller radius added to the arm length for a UAV's disc \[m\].
    pub propeller_radius: f64,
    /// Half-width of the bar \[m\].
    pub bar_radius: f64,
}

impl Default for PlanningSpec {
    /// The planning of the paper's obstacle experiments (sec. VII) as this plant flies it: 1 m/s
    /// cruise, a waypoint every 1.5 m, the experiment's force bounds, turns of 3 m radius or
    /// wider, a 1 m margin, 0.1 m propellers, a 2 cm bar; what a task file's
    /// `[task.world.planning]` leaves out.
    fn default() -> Self {
        Self {
            v_max: 1.0,
            waypoint_spacing: 1.5,
            bounds: ForceBounds::experiment(),
            min_radius: 3.0,
            margin: 1.0,
            propeller_radius: 0.1,
            bar_radius: 0.02,
        }
    }
}

impl PlanningSpec {
    /// Every field finite, the speeds, spacing and radius > 0, the clearances >= 0 and the bounds
    /// an interval; errors name `world.planning.<field>`.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |name: &str, reason: String| PlanError::InvalidSpec {
            field: format!("world.planning.{name}"),
            reason,
        };
        for (name, v) in [
            ("v_max", self.v_max),
            ("waypoint_spacing", self.waypoint_spacing),
            ("min_radius", self.min_radius),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(name, format!("must be finite and > 0, got {v}")));
            }
        }
        for (name, v) in [
            ("margin", self.margin),
            ("propeller_radius", self.propeller_radius),
            ("bar_radius", self.bar_radius),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(name, format!("must be finite and >= 0, got {v}")));
            }
        }
        self.bounds
            .validate()
            .map_err(|e| bad("bounds", e.to_string()))
    }
}

/// A plan of the leader: the hybrid A* path and its checked minimum-snap reference.
#[derive(Debug, Clone)]
pub struct Plan {
    pub path: Path,
    pub reference: PlannedReference,
}

/// The leader's planner and its planning problem: the map it knows, the goal, how it plans.
#[derive(Debug, Clone)]
pub struct RoutePlanner {
    planner: HybridAStar,
    goal: Pose,
    planning: PlanningSpec,
}

impl RoutePlanner {
    /// The leader's planner on `map` (the static map it is given before take-off) for this
    /// payload and leader quadrotor: the footprint of [`Footprint::from_params`] (cable lean at
    /// the force budget) and the turning radius max([`min_turning_radius`], `min_radius`) at
    /// `v_max`. `bounds` are the leader controller's own, if it has them.
    pub fn new(
        map: OccupancyMap,
        goal: Pose,
        planning: PlanningSpec,
        payload: &PayloadParams,
        leader: &QuadParams,
        bounds: Option<ForceBounds>,
    ) -> Result<Self, PlanError> {
        planning.validate()?;
        let p = &planning;
        let bounds = bounds.unwrap_or(p.bounds);
        let r_min = min_turning_radius(payload, &bounds, p.v_max)?.max(p.min_radius);
        let footprint = Footprint::from_params(
            payload,
            leader,
            &bounds,
            p.propeller_radius,
            p.bar_radius,
            p.margin,
        )?;
        let planner = HybridAStar::new(map, footprint, PlannerConfig::for_radius(r_min))?;
        Ok(Self {
            planner,
            goal,
            planning,
        })
    }

    /// Hybrid A* from `start` to the goal and the clearance-checked minimum-snap reference
    /// (through the waypoints [`HybridAStar::reference`] checked, re-timed by [`retime`] when that
    /// stays clear).
    pub fn plan(&self, start: Pose) -> Result<Plan, PlanError> {
        let planner = &self.planner;
        let path = planner.plan(start, self.goal)?;
        let mut reference =
            planner.reference(&path, self.planning.waypoint_spacing, self.planning.v_max)?;
        if let Ok(ms) = retime(&reference.waypoints, self.planning.v_max) {
            if let Some(slack) = min_slack(planner, &ms) {
                if slack > 0.0 {
                    reference.minsnap = ms;
                    reference.min_slack = slack;
                }
            }
        }
        Ok(Plan { path, reference })
    }

    /// The underlying hybrid A* planner (its map holds the obstacles added so far).
    pub fn planner(&self) -> &HybridAStar {
        &self.planner
    }

    /// Marks the box [min, max] occupied in the leader's map.
    pub fn add_box(&mut self, min: Vector2<f64>, max: Vector2<f64>) -> Result<(), PlanError> {
        self.planner.add_box(min, max)
    }

    /// Whether the footprint at `pose` is clear by the planner's margin.
    pub fn is_clear(&self, pose: &Pose) -> bool {
        self.planner.is_clear(pose)
    }
}

/// Time allocation for minimum snap (sec. VII-B; the paper sets segment times by hand): each
/// segment takes its chord length at cruising speed, the first and last twice that (they start or
/// end at rest, so their mean speed is about half the cruise), and all times are then scaled
/// together so that the peak speed is `v_max`. Times proportional to the chords alone make the
/// first segment overshoot to the peak and the rest crawl at half of it with dips below a fifth
/// (the spline rings after the start), which leaves the leader's unicycle controller (eqs 42-44)
/// with near-zero reference speeds mid-route.
pub fn retime(waypoints: &[Vector2<f64>], v_max: f64) -> Result<MinSnap, MinSnapError> {
    let n = waypoints.len().saturating_sub(1);
    let mut times: Vec<f64> = waypoints
        .windows(2)
        .map(|w| (w[1] - w[0]).norm() / v_max)
        .collect();
    if n >= 2 {
        times[0] *= 2.0;
        times[n - 1] *= 2.0;
    } else if n == 1 {
        times[0] *= 2.0;
    }
    let trial = MinSnap::new(waypoints, &times)?;
    let scale = trial.peak_speed() / v_max;
    if !(scale.is_finite() && scale > 0.0) {
        return Ok(trial);
    }
    let scaled: Vec<f64> = times.iter().map(|t| t * scale).collect();
    MinSnap::new(waypoints, &scaled)
}

/// Smallest footprint slack of `planner` along `ms`, sampled so that no footprint point moves
/// more than half a map cell between samples; None for an empty trajectory.
fn min_slack(planner: &HybridAStar, ms: &MinSnap) -> Option<f64> {
    let fp = planner.footprint();
    let sweep = ms.peak_speed().max(1e-9) * (1.0 + fp.bar_length / planner.config().r_min);
    let dt = 0.5 * planner.map().resolution() / sweep;
    let n = (ms.duration() / dt).ceil() as usize;
    (0..=n)
        .map(|k| {
            let s = ms.sample((k as f64 * dt).min(ms.duration()));
            fp.slack(planner.field(), &Pose::new(s.p.x, s.p.y, s.theta))
        })
        .reduce(f64::min)
}

/// One plan of the leader, for plots and reports.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlanRecord {
    /// When the plan took effect \[s\].
    pub t: f64,
    /// The pose of c2 it started from (the leader's estimate, or its reference).
    pub start: Pose,
    /// Dense hybrid A* path of c2: [x, y, theta].
    pub path: Vec<[f64; 3]>,
    /// Waypoints handed to minimum snap.
    pub waypoints: Vec<[f64; 2]>,
    /// The smoothed reference of c2 in run time: [t, x, y].
    pub reference: Vec<[f64; 3]>,
    /// Nodes hybrid A* expanded.
    pub expanded: usize,
    /// Wall-clock planning time (search and smoothing) \[ms\].
    pub planning_ms: f64,
}

impl PlanRecord {
    /// The record of `plan`, which took effect at `t` from `start`.
    pub fn new(t: f64, start: Pose, plan: &Plan, planning_ms: f64) -> Self {
        let ms = &plan.reference.minsnap;
        let n = (ms.duration() / 0.05).ceil() as usize;
        let reference = (0..=n)
            .map(|k| {
                let tau = (k as f64 * 0.05).min(ms.duration());
                let s = ms.sample(tau);
                [t + tau, s.p.x, s.p.y]
            })
            .collect();
        PlanRecord {
            t,
            start,
            path: plan
                .path
                .poses
                .iter()
                .map(|p| [p.x, p.y, p.theta])
                .collect(),
            waypoints: plan
                .reference
                .waypoints
                .iter()
                .map(|w| [w.x, w.y])
                .collect(),
            reference,
            expanded: plan.path.expanded,
            planning_ms,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retime_reaches_the_peak_speed_and_cruises_near_it() {
        // Eight equal 1.5 m segments on a straight line: the interior should cruise close to the
        // peak instead of dipping as with times proportional to the chords.
        let wps: Vec<Vector2<f64>> = (0..9).map(|k| Vector2::new(1.5 * k as f64, 0.0)).collect();
        let ms = retime(&wps, 1.0).unwrap();
        assert!((ms.peak_speed() - 1.0).abs() < 1e-3);
        let mid = ms.waypoint_times()[4];
        assert!(ms.sample(mid).v_r > 0.9, "{}", ms.sample(mid).v_r);
        let t = ms.segment_times();
        assert!((t[0] / t[1] - 2.0).abs() < 1e-9 && (t[7] / t[6] - 2.0).abs() < 1e-9);
    }
}
