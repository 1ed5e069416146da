//! The true obstacle map of a planning Task (paper sec. VII): the static map plus the
//! obstacles that have popped up, the leader's obstacle sensor that looks at them, the collision
//! check of the true system against it, and the plain data the plots read. The leader's own map,
//! detections and plans live in its stack.

use crate::error::TaskError;
use crate::scenarios::ObstacleMap;
use nalgebra::Vector2;
use serde::Serialize;
use tandemlift_baselines::planning::{DistanceField, OccupancyMap, PlanError, PlanRecord, Pose};
use tandemlift_env::sensors::{ObstacleSensor, ObstacleSensorSettings};
use tandemlift_env::{GroundTruth, ObstacleBox, ObstacleMeasurements};

/// A popped-up obstacle and when the leader detected it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PopupRecord {
    pub time: f64,
    pub min: [f64; 2],
    pub max: [f64; 2],
    /// When the leader detected it \[s\] (None: not yet, or it has not appeared).
    pub detected: Option<f64>,
}

/// What a Python plot of a map needs: an image of `height` rows of `width` cells, row 0 at
/// y = origin.y (draw with `origin='lower'`), cell size `resolution`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MapPlotData {
    pub width: usize,
    pub height: usize,
    pub resolution: f64,
    pub origin: [f64; 2],
    /// Row-major, 1 = occupied.
    pub occupied: Vec<u8>,
}

impl MapPlotData {
    /// The plot data of `map`.
    pub fn of(map: &OccupancyMap) -> Self {
        let origin = map.origin();
        Self {
            width: map.width(),
            height: map.height(),
            resolution: map.resolution(),
            origin: [origin.x, origin.y],
            occupied: map.occupancy().iter().map(|&o| o as u8).collect(),
        }
    }
}

/// The obstacle map of a run as plain data: the true occupancy (static map plus the popped-up
/// obstacles that have appeared), the leader's plans, the popups.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObstacleView {
    pub map: MapPlotData,
    pub start: Pose,
    pub goal: Pose,
    pub goal_tolerance: f64,
    pub popups: Vec<PopupRecord>,
    pub plans: Vec<PlanRecord>,
    /// Radius of the true rotor discs and half-width of the bar the collision check uses \[m\].
    pub uav_radius: f64,
    pub bar_radius: f64,
}

/// The true obstacle map of a run: what the leader's map does not know.
pub(crate) struct ObstacleState {
    pub(crate) obstacles: ObstacleMap,
    /// Ground truth: the static map plus every popup that has appeared.
    pub(crate) truth_map: OccupancyMap,
    pub(crate) truth_field: DistanceField,
    pub(crate) appeared: Vec<bool>,
    /// Rotor disc radius of the true UAVs (arm + propeller, no margin) [m].
    pub(crate) uav_radius: f64,
    pub(crate) bar_radius: f64,
    /// Smallest true clearance seen between the system and an obstacle [m].
    pub(crate) min_clearance: f64,
    /// Closest c2 came to the goal once the leader's reference had arrived there [m].
    pub(crate) closest_after_arrival: f64,
    /// The leader's obstacle sensor: it samples at every outer period of the stacks, without
    /// a range limit or noise, so the leader sees each obstacle present (its stack then applies
    /// the world's `sensing_range` to its own estimate of c2).
    sensor: ObstacleSensor,
}

/// Exact test of a disc against the occupied cells (as squares) of `map`; outside the map counts
/// as occupied. Returns whether they overlap.
fn disc_hits(map: &OccupancyMap, field: &DistanceField, c: Vector2<f64>, r: f64) -> bool {
    // Fast path: the distance field's lower bound proves most discs clear with one look-up.
    if field.clearance(c.x, c.y) > r {
        return false;
    }
    let res = map.resolution();
    let o = map.origin();
    let lo = ((c - Vector2::new(r, r) - o) / res).map(|v| v.floor());
    let hi = ((c + Vector2::new(r, r) - o) / res).map(|v| v.floor());
    if lo.x < 0.0 || lo.y < 0.0 || hi.x >= map.width() as f64 || hi.y >= map.height() as f64 {
        return true;
    }
    let h = 0.5 * res;
    for j in lo.y as usize..=hi.y as usize {
        for i in lo.x as usize..=hi.x as usize {
            if map.is_occupied_cell(i, j) {
                let cc = map.cell_center(i, j);
                let dx = ((c.x - cc.x).abs() - h).max(0.0);
                let dy = ((c.y - cc.y).abs() - h).max(0.0);
                if dx * dx + dy * dy <= r * r {
                    return true;
                }
            }
        }
    }
    false
}

impl ObstacleState {
    /// The true obstacle map of `obstacles` for UAVs of arm length `quad_arm`, its obstacle sensor set
    /// by `sensor` (by default sampling every outer `period`) at physics step `dt`, its noise
    /// stream from `seed`.
    pub(crate) fn new(
        obstacles: &ObstacleMap,
        quad_arm: f64,
        sensor: &ObstacleSensorSettings,
        period: f64,
        dt: f64,
        seed: u64,
    ) -> Result<Self, TaskError> {
        let truth_map = (*obstacles.map).clone();
        let truth_field = truth_map.distance_field();
        let sensor = ObstacleSensor::new(&sensor.config(period), dt, seed)?;
        Ok(Self {
            truth_field,
            truth_map,
            appeared: vec![false; obstacles.popups.len()],
            uav_radius: quad_arm + obstacles.planning.propeller_radius,
            bar_radius: obstacles.planning.bar_radius,
            min_clearance: f64::INFINITY,
            closest_after_arrival: f64::INFINITY,
            obstacles: obstacles.clone(),
            sensor,
        })
    }

    /// The true system against the true world: the bar c2 -> c1 as a capsule and a rotor disc
    /// around each UAV's horizontal position. Some(description) on contact. The bar is sampled
    /// every quarter cell with discs widened by a quarter cell, which covers the capsule.
    pub(crate) fn collision(&mut self, truth: &GroundTruth) -> Option<String> {
        let map = &self.truth_map;
        let field = &self.truth_field;
        let res = map.resolution();
        let leader = truth.leader.position.xy();
        let follower = truth.follower.position.xy();
        let (c1, c2) = (truth.c1_position.xy(), truth.c2_position.xy());
        let clearance = [
            field.clearance(leader.x, leader.y) - self.uav_radius,
            field.clearance(follower.x, follower.y) - self.uav_radius,
            field.clearance(c1.x, c1.y) - self.bar_radius,
            field.clearance(c2.x, c2.y) - self.bar_radius,
        ]
        .into_iter()
        .fold(f64::INFINITY, f64::min);
        self.min_clearance = self.min_clearance.min(clearance.max(0.0));
        for (what, p) in [("leader", leader), ("follower", follower)] {
            if disc_hits(map, field, p, self.uav_radius) {
                return Some(format!(
                    "the {what} UAV hit an obstacle (or left the map) at ({:.2}, {:.2})",
                    p.x, p.y
                ));
            }
        }
        let n = ((c1 - c2).norm() / (0.25 * res)).ceil().max(1.0) as usize;
        for k in 0..=n {
            let p = c2 + (c1 - c2) * (k as f64 / n as f64);
            if disc_hits(map, field, p, self.bar_radius + 0.25 * res) {
                return Some(format!(
                    "the payload hit an obstacle (or left the map) at ({:.2}, {:.2})",
                    p.x, p.y
                ));
            }
        }
        None
    }

    /// Popups whose time has come join the true world (within half a physics step `half_dt`),
    /// then the obstacle sensor looks at the obstacles present, in the scenario's order, from
    /// the leader of `truth` at physics step `step`. Returns what it reports.
    pub(crate) fn sense(
        &mut self,
        t: f64,
        half_dt: f64,
        step: u64,
        truth: &GroundTruth,
    ) -> Result<ObstacleMeasurements, TaskError> {
        let mut changed = false;
        for (k, o) in self.obstacles.popups.iter().enumerate() {
            if !self.appeared[k] && t >= o.time - half_dt {
                self.appeared[k] = true;
                self.truth_map
                    .add_box(o.min, o.max)
                    .map_err(PlanError::from)?;
                changed = true;
            }
        }
        if changed {
            self.truth_field = self.truth_map.distance_field();
        }
        let present: Vec<ObstacleBox> = self
            .obstacles
            .popups
            .iter()
            .enumerate()
            .filter(|(k, _)| self.appeared[*k])
            .map(|(id, o)| ObstacleBox {
                id,
                min: o.min,
                max: o.max,
            })
            .collect();
        self.sensor.sample(step, truth, &present);
        Ok(self.sensor.measurements())
    }
}
