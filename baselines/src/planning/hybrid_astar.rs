//! Hybrid A* for the payload's point c2 (paper sec. VII-A, after Petereit et al. 2012 and Dolgov
//! et al. 2010), with Dubins curves ([`super::dubins`]) as its analytic expansion and the
//! hand-over of the path to the minimum-snap generator (sec. VII-B, eqs 73-74).
//!
//! Model: under Assumption 3 c2 has no transverse velocity, so it moves like the rear axle of a
//! car whose front axle is c1: a unicycle x' = v cos th, y' = v sin th, th' = v kappa, driven
//! forward only (the leader tows the payload). Paths are chains of arcs of constant curvature
//! |kappa| <= 1 / R_min of one fixed length, the motion primitives.
//!
//! Search: states are continuous (x, y, theta); the closed set is a grid over (x, y, theta) cells
//! whose first expanded state wins (Dolgov's "hybrid" rule). The heuristic is the max of
//! - the Dubins distance to the goal ignoring obstacles (non-holonomic without obstacles), and
//! - an 8-connected Dijkstra distance over a coarse grid of the map computed once from the goal,
//!   where a coarse cell is free when some map cell inside it leaves c2's UAV disc clear
//!   (holonomic with obstacles). A start whose coarse cell this Dijkstra does not reach is
//!   reported [`PlanError::Unreachable`] before any search.
//!
//! Every `analytic_every` expansions, and at every expansion within `analytic_range` of the goal,
//! the shortest Dubins path to the exact goal pose is tried; if its footprint is clear along it the
//! search ends there.

use super::dubins::{angle_diff, arc, dubins_shortest, wrap_2pi, DubinsPath};
use super::footprint::Footprint;
use super::map::{DistanceField, OccupancyMap};
use super::{PlanError, PlanPlotData, Pose};
use crate::check::{fields, InvalidParameter};
use crate::minsnap::MinSnap;
use crate::reference::Reference;
use nalgebra::Vector2;
use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};
use std::f64::consts::TAU;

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

/// The holonomic-with-obstacles heuristic: Dijkstra distances \[m\] from the goal over a coarse grid.
#[derive(Debug, Clone)]
pub struct HeuristicGrid {
    width: usize,
    height: usize,
    cell: f64,
    origin: Vector2<f64>,
    dist: Vec<f64>,
}

impl HeuristicGrid {
    /// Distance-to-goal estimate of world point (x, y); infinite if unreachable or off the map.
    /// The coarse cell's Dijkstra value less one cell diagonal, since it is measured between cell
    /// centres.
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let fx = (x - self.origin.x) / self.cell;
        let fy = (y - self.origin.y) / self.cell;
        if !(fx >= 0.0 && fy >= 0.0 && fx < self.width as f64 && fy < self.height as f64) {
            return f64::INFINITY;
        }
        let d = self.dist[fy as usize * self.width + fx as usize];
        (d - std::f64::consts::SQRT_2 * self.cell).max(0.0)
    }
}

#[derive(Clone, Copy, PartialEq)]
struct Open {
    f: f64,
    node: usize,
}
impl Eq for Open {}
impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        // Min-heap on f; ties broken towards later (deeper) nodes.
        other
            .f
            .total_cmp(&self.f)
            .then_with(|| self.node.cmp(&other.node))
    }
}
impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

#[derive(Debug, Clone, Copy)]
struct Node {
    pose: Pose,
    g: f64,
    parent: Option<usize>,
    kappa: f64,
}

/// A planned path of c2: dense poses along the primitives and the final Dubins curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    /// Poses from start to goal, spaced by at most the map resolution / (1 + L kappa_max).
    pub poses: Vec<Pose>,
    /// Arc length of c2 at each pose \[m\].
    pub arc_length: Vec<f64>,
    /// Nodes the search expanded.
    pub expanded: usize,
    /// Whether the path ends with a Dubins analytic expansion (so exactly at the goal).
    pub analytic: bool,
}

impl Path {
    /// Total length \[m\].
    pub fn length(&self) -> f64 {
        self.arc_length.last().copied().unwrap_or(0.0)
    }

    /// Indices of poses about `spacing` \[m\] of arc length apart, first and last included; the one
    /// before the last is dropped if it would leave a final segment shorter than spacing / 2.
    pub fn waypoint_indices(&self, spacing: f64) -> Result<Vec<usize>, PlanError> {
        PlanError::positive(&[("spacing", spacing)])?;
        let n = self.poses.len();
        if n < 2 {
            return Ok((0..n).collect());
        }
        let total = self.length();
        let mut idx = vec![0];
        let mut next = spacing;
        for (k, &s) in self.arc_length.iter().enumerate().take(n - 1).skip(1) {
            if s >= next {
                if total - s < 0.5 * spacing {
                    break;
                }
                idx.push(k);
                next = s + spacing;
            }
        }
        idx.push(n - 1);
        Ok(idx)
    }

    /// Waypoints of c2 for [`MinSnap`], about `spacing` \[m\] apart along the path.
    pub fn waypoints(&self, spacing: f64) -> Result<Vec<Vector2<f64>>, PlanError> {
        Ok(self
            .waypoint_indices(spacing)?
            .into_iter()
            .map(|k| Vector2::new(self.poses[k].x, self.poses[k].y))
            .collect())
    }

    /// The minimum-snap reference through the waypoints at peak speed `v_max`
    /// ([`MinSnap::with_speed`]), without a clearance check; see [`HybridAStar::reference`].
    pub fn to_reference(&self, spacing: f64, v_max: f64) -> Result<MinSnap, PlanError> {
        Ok(MinSnap::with_speed(&self.waypoints(spacing)?, v_max)?)
    }

    /// The largest curvature along the dense path from the positions alone (Menger curvature of
    /// consecutive triples) [1/m].
    pub fn max_curvature(&self) -> f64 {
        self.poses
            .windows(3)
            .map(|w| {
                let a = Vector2::new(w[1].x - w[0].x, w[1].y - w[0].y);
                let b = Vector2::new(w[2].x - w[1].x, w[2].y - w[1].y);
                let c = Vector2::new(w[2].x - w[0].x, w[2].y - w[0].y);
                let den = a.norm() * b.norm() * c.norm();
                if den > 0.0 {
                    2.0 * (a.x * b.y - a.y * b.x).abs() / den
                } else {
                    0.0
                }
            })
            .fold(0.0, f64::max)
    }
}

/// A reference that was checked for clearance.
#[derive(Debug, Clone)]
pub struct PlannedReference {
    pub minsnap: MinSnap,
    /// The waypoints it passes through (after refinement).
    pub waypoints: Vec<Vector2<f64>>,
    /// Rounds of waypoint insertion that were needed.
    pub refinements: usize,
    /// Smallest footprint slack along the sampled reference \[m\] (> 0: clear by the margin).
    pub min_slack: f64,
}

/// The planner: a map, its distance field, the footprint and the search settings.
#[derive(Debug, Clone)]
pub struct HybridAStar {
    map: OccupancyMap,
    field: DistanceField,
    footprint: Footprint,
    config: PlannerConfig,
}

/// Refinement rounds of [`HybridAStar::reference`] before it reports a collision.
const MAX_REFINEMENTS: usize = 6;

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

    /// The holonomic-with-obstacles heuristic for `goal` (Dijkstra over the coarse grid).
    pub fn heuristic_grid(&self, goal: &Pose) -> HeuristicGrid {
        let res = self.map.resolution();
        // Coarse cells at least one map cell wide, so every coarse cell holds a map cell centre.
        let hc = self.config.heuristic_cell.max(res);
        let origin = self.map.origin();
        let cw = ((self.map.width() as f64 * res) / hc).ceil() as usize;
        let ch = ((self.map.height() as f64 * res) / hc).ceil() as usize;
        let need = self.footprint.point_radius();
        let mut free = vec![false; cw * ch];
        let half_diag = res * std::f64::consts::FRAC_1_SQRT_2;
        for j in 0..self.map.height() {
            let cj = (((j as f64 + 0.5) * res) / hc) as usize;
            for i in 0..self.map.width() {
                if self.field.cell_distance(i, j) - half_diag > need {
                    let ci = (((i as f64 + 0.5) * res) / hc) as usize;
                    free[cj.min(ch - 1) * cw + ci.min(cw - 1)] = true;
                }
            }
        }
        let mut dist = vec![f64::INFINITY; cw * ch];
        let gx = ((goal.x - origin.x) / hc).floor();
        let gy = ((goal.y - origin.y) / hc).floor();
        let grid = |dist| HeuristicGrid {
            width: cw,
            height: ch,
            cell: hc,
            origin,
            dist,
        };
        if !(gx >= 0.0 && gy >= 0.0 && (gx as usize) < cw && (gy as usize) < ch) {
            return grid(dist);
        }
        let g = gy as usize * cw + gx as usize;
        dist[g] = 0.0;
        let mut heap = BinaryHeap::new();
        heap.push(Open { f: 0.0, node: g });
        let diag = std::f64::consts::SQRT_2 * hc;
        while let Some(Open { f, node }) = heap.pop() {
            if f > dist[node] {
                continue;
            }
            let (x, y) = ((node % cw) as i64, (node / cw) as i64);
            for (dx, dy) in [
                (1, 0),
                (-1, 0),
                (0, 1),
                (0, -1),
                (1, 1),
                (1, -1),
                (-1, 1),
                (-1, -1),
            ] {
                let (nx, ny) = (x + dx, y + dy);
                if nx < 0 || ny < 0 || nx >= cw as i64 || ny >= ch as i64 {
                    continue;
                }
                let k = ny as usize * cw + nx as usize;
                if !free[k] {
                    continue;
                }
                let nd = f + if dx != 0 && dy != 0 { diag } else { hc };
                if nd < dist[k] {
                    dist[k] = nd;
                    heap.push(Open { f: nd, node: k });
                }
            }
        }
        grid(dist)
    }

    /// Plans a forward-only path of c2 from `start` to `goal` (both poses of c2 with the bar
    /// heading).
    pub fn plan(&self, start: Pose, goal: Pose) -> Result<Path, PlanError> {
        self.check_ends(&start, &goal)?;
        let h = self.heuristic_grid(&goal);
        self.plan_with(start, goal, &h)
    }

    fn check_ends(&self, start: &Pose, goal: &Pose) -> Result<(), PlanError> {
        if !self.is_clear(start) {
            return Err(PlanError::StartInCollision {
                x: start.x,
                y: start.y,
                theta: start.theta,
            });
        }
        if !self.is_clear(goal) {
            return Err(PlanError::GoalInCollision {
                x: goal.x,
                y: goal.y,
                theta: goal.theta,
            });
        }
        Ok(())
    }

    /// Sub-steps per primitive so that no footprint point (c1 moves fastest, by ds (1 + L kappa))
    /// travels more than one map cell between collision checks.
    fn substeps(&self) -> usize {
        let kmax = 1.0 / self.config.r_min;
        let sweep = self.config.step * (1.0 + self.footprint.bar_length * kmax);
        (sweep / self.map.resolution()).ceil().max(1.0) as usize
    }

    /// [`HybridAStar::plan`] with a precomputed heuristic grid for the same goal.
    pub fn plan_with(
        &self,
        start: Pose,
        goal: Pose,
        h2d: &HeuristicGrid,
    ) -> Result<Path, PlanError> {
        self.check_ends(&start, &goal)?;
        let c = &self.config;
        if !h2d.at(start.x, start.y).is_finite() {
            return Err(PlanError::Unreachable {
                reason: "no obstacle-free route of c2's UAV disc joins start and goal",
                expanded: 0,
            });
        }
        let extra = c.smoothing_allowance.min(
            0.5 * self
                .footprint
                .slack(&self.field, &start)
                .min(self.footprint.slack(&self.field, &goal)),
        );
        let clear = |p: &Pose| self.footprint.is_clear_by(&self.field, p, extra);
        let r = c.r_min;
        let kmax = 1.0 / r;
        let curvatures: Vec<f64> = (-(c.curvature_steps as i64)..=c.curvature_steps as i64)
            .map(|k| kmax * k as f64 / c.curvature_steps as f64)
            .collect();
        let nsub = self.substeps();
        let ds = c.step / nsub as f64;
        let origin = self.map.origin();
        let nx = ((self.map.width() as f64 * self.map.resolution()) / c.xy_cell).ceil() as u64 + 1;
        let ny = ((self.map.height() as f64 * self.map.resolution()) / c.xy_cell).ceil() as u64 + 1;
        let bins = c.heading_bins as u64;
        let key = |p: &Pose| -> u64 {
            let ix = ((p.x - origin.x) / c.xy_cell).floor().max(0.0) as u64;
            let iy = ((p.y - origin.y) / c.xy_cell).floor().max(0.0) as u64;
            let it = ((wrap_2pi(p.theta) / TAU) * bins as f64) as u64 % bins;
            (it * ny + iy.min(ny - 1)) * nx + ix.min(nx - 1)
        };
        let heuristic = |p: &Pose| -> f64 {
            let dub = dubins_shortest(p, &goal, r).map_or(0.0, |d| d.length());
            c.heuristic_weight * dub.max(h2d.at(p.x, p.y))
        };

        let mut nodes = vec![Node {
            pose: start,
            g: 0.0,
            parent: None,
            kappa: 0.0,
        }];
        let mut best: HashMap<u64, f64> = HashMap::new();
        let mut closed: HashMap<u64, ()> = HashMap::new();
        best.insert(key(&start), 0.0);
        let mut open = BinaryHeap::new();
        open.push(Open {
            f: heuristic(&start),
            node: 0,
        });
        let mut expanded = 0usize;
        while let Some(Open { node, .. }) = open.pop() {
            let cur = nodes[node];
            let k = key(&cur.pose);
            if closed.insert(k, ()).is_some() {
                continue;
            }
            let dpos = (cur.pose.x - goal.x).hypot(cur.pose.y - goal.y);
            if dpos <= c.goal_tolerance
                && angle_diff(cur.pose.theta, goal.theta).abs() <= c.heading_tolerance
            {
                return Ok(self.reconstruct(&nodes, node, None, ds, expanded));
            }
            if expanded >= c.max_expansions {
                return Err(PlanError::NodeBudgetExhausted { expanded });
            }
            expanded += 1;
            if dpos <= c.analytic_range || expanded.is_multiple_of(c.analytic_every) {
                if let Some(d) = dubins_shortest(&cur.pose, &goal, r) {
                    if self.dubins_clear(&d, ds, extra) {
                        return Ok(self.reconstruct(&nodes, node, Some(d), ds, expanded));
                    }
                }
            }
            'prim: for &kappa in &curvatures {
                let mut p = cur.pose;
                for _ in 0..nsub {
                    p = arc(&p, kappa, ds);
                    if !clear(&p) {
                        continue 'prim;
                    }
                }
                let kn = key(&p);
                if closed.contains_key(&kn) {
                    continue;
                }
                let g = cur.g
                    + c.step
                        * (1.0
                            + c.turn_penalty * kappa.abs() / kmax
                            + c.switch_penalty * (kappa - cur.kappa).abs() / kmax);
                if best.get(&kn).is_some_and(|&b| b <= g) {
                    continue;
                }
                let hv = heuristic(&p);
                if !hv.is_finite() {
                    continue;
                }
                best.insert(kn, g);
                nodes.push(Node {
                    pose: p,
                    g,
                    parent: Some(node),
                    kappa,
                });
                open.push(Open {
                    f: g + hv,
                    node: nodes.len() - 1,
                });
            }
        }
        Err(PlanError::Unreachable {
            reason: "every forward motion from the start was explored without reaching the goal",
            expanded,
        })
    }

    fn dubins_clear(&self, d: &DubinsPath, ds: f64, extra: f64) -> bool {
        let n = (d.length() / ds).ceil() as usize;
        (1..=n).all(|k| {
            let p = d.sample(k as f64 * d.length() / n as f64);
            self.footprint.is_clear_by(&self.field, &p, extra)
        })
    }

    fn reconstruct(
        &self,
        nodes: &[Node],
        last: usize,
        tail: Option<DubinsPath>,
        ds: f64,
        expanded: usize,
    ) -> Path {
        let mut chain = vec![last];
        while let Some(p) = nodes[*chain.last().unwrap_or(&0)].parent {
            chain.push(p);
        }
        chain.reverse();
        let mut poses = vec![nodes[chain[0]].pose];
        let nsub = self.substeps();
        for w in chain.windows(2) {
            let child = &nodes[w[1]];
            let mut p = nodes[w[0]].pose;
            for _ in 0..nsub {
                p = arc(&p, child.kappa, ds);
                poses.push(p);
            }
        }
        if let Some(d) = &tail {
            let n = (d.length() / ds).ceil() as usize;
            for k in 1..=n {
                poses.push(d.sample(k as f64 * d.length() / n as f64));
            }
        }
        let mut arc_length = Vec::with_capacity(poses.len());
        let mut s = 0.0;
        for (k, p) in poses.iter().enumerate() {
            if k > 0 {
                s += (p.x - poses[k - 1].x).hypot(p.y - poses[k - 1].y);
            }
            arc_length.push(s);
        }
        Path {
            poses,
            arc_length,
            expanded,
            analytic: tail.is_some(),
        }
    }

    /// Poses of a reference at times close enough that no footprint point moves more than half a
    /// map cell between samples (c1 moves at most v (1 + L kappa_max)), with the times.
    fn reference_poses(&self, ms: &MinSnap) -> Vec<(f64, Pose)> {
        let sweep =
            ms.peak_speed().max(1e-9) * (1.0 + self.footprint.bar_length / self.config.r_min);
        let dt = 0.5 * self.map.resolution() / sweep;
        let n = (ms.duration() / dt).ceil() as usize;
        (0..=n)
            .map(|k| {
                let t = (k as f64 * dt).min(ms.duration());
                let s = ms.sample(t);
                (t, Pose::new(s.p.x, s.p.y, s.theta))
            })
            .collect()
    }

    /// The minimum-snap reference (sec. VII-B) through waypoints of `path` about `spacing` \[m\]
    /// apart, at peak speed `v_max` [m/s], checked for clearance: minimum snap cuts corners, so
    /// the smoothed reference is sampled with the footprint at its reference heading, and while it
    /// collides a waypoint from the dense path is inserted in the middle of every colliding segment
    /// (at most 6 rounds). Still colliding -> [`PlanError::ReferenceCollides`].
    pub fn reference(
        &self,
        path: &Path,
        spacing: f64,
        v_max: f64,
    ) -> Result<PlannedReference, PlanError> {
        let mut idx = path.waypoint_indices(spacing)?;
        let mut refinements = 0;
        loop {
            let wps: Vec<Vector2<f64>> = idx
                .iter()
                .map(|&k| Vector2::new(path.poses[k].x, path.poses[k].y))
                .collect();
            let ms = MinSnap::with_speed(&wps, v_max)?;
            let knots = ms.waypoint_times().to_vec();
            let mut bad_segments = Vec::new();
            let mut first_bad = None;
            let mut min_slack = f64::INFINITY;
            for (t, pose) in self.reference_poses(&ms) {
                let slack = self.footprint.slack(&self.field, &pose);
                min_slack = min_slack.min(slack);
                if slack <= 0.0 {
                    first_bad.get_or_insert((t, Vector2::new(pose.x, pose.y)));
                    let seg = knots.partition_point(|&kt| kt <= t).saturating_sub(1);
                    let seg = seg.min(idx.len() - 2);
                    if bad_segments.last() != Some(&seg) {
                        bad_segments.push(seg);
                    }
                }
            }
            let Some((t, p)) = first_bad else {
                return Ok(PlannedReference {
                    minsnap: ms,
                    waypoints: wps,
                    refinements,
                    min_slack,
                });
            };
            let mut inserted = false;
            for &seg in bad_segments.iter().rev() {
                let (a, b) = (idx[seg], idx[seg + 1]);
                if b > a + 1 {
                    idx.insert(seg + 1, (a + b) / 2);
                    inserted = true;
                }
            }
            if !inserted || refinements >= MAX_REFINEMENTS {
                return Err(PlanError::ReferenceCollides {
                    t,
                    x: p.x,
                    y: p.y,
                    attempts: refinements,
                });
            }
            refinements += 1;
        }
    }

    /// Plain data for a Python plot of a planning result.
    pub fn plot_data(&self, path: &Path, reference: Option<&PlannedReference>) -> PlanPlotData {
        let mut ref_samples = Vec::new();
        if let Some(r) = reference {
            let n = (r.minsnap.duration() / 0.05).ceil() as usize;
            for k in 0..=n {
                let t = (k as f64 * 0.05).min(r.minsnap.duration());
                let s = r.minsnap.sample(t);
                ref_samples.push([t, s.p.x, s.p.y]);
            }
        }
        PlanPlotData {
            map: self.map.plot_data(),
            path: path.poses.iter().map(|p| [p.x, p.y, p.theta]).collect(),
            path_c1: path
                .poses
                .iter()
                .map(|p| {
                    let (x, y) = self.footprint.c1(p);
                    [x, y]
                })
                .collect(),
            waypoints: reference
                .map(|r| r.waypoints.iter().map(|w| [w.x, w.y]).collect())
                .unwrap_or_default(),
            reference: ref_samples,
            uav_radius: self.footprint.uav_radius,
            bar_radius: self.footprint.bar_radius,
            margin: self.footprint.margin,
            min_turning_radius: self.config.r_min,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::dubins::*;
    use super::super::turning::*;
    use super::*;
    use crate::leader_control::ForceBounds;
    use std::f64::consts::PI;
    use tandemlift_env::params::PayloadParams;
    use tandemlift_env::params::QuadParams;

    const MAZE_PATH: &str = include_str!("../../maps/maze_path.txt");
    const MAZE_BLOCKED: &str = include_str!("../../maps/maze_blocked.txt");
    const BENCH: &[u8] = include_bytes!("../../maps/bench20.pgm");

    fn sim_footprint() -> Footprint {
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

    fn planner(map: OccupancyMap, v_max: f64) -> HybridAStar {
        let r = min_turning_radius(
            &PayloadParams::simulation(),
            &ForceBounds::experiment(),
            v_max,
        )
        .unwrap();
        HybridAStar::new(map, sim_footprint(), PlannerConfig::for_radius(r)).unwrap()
    }

    fn maze(text: &str) -> OccupancyMap {
        OccupancyMap::from_text_grid(text, 0.25, Vector2::zeros()).unwrap()
    }

    /// Checks a path against the physics it must respect: curvature from positions, forward
    /// motion, clearance of every dense pose, and the end points.
    fn check_path(pl: &HybridAStar, path: &Path, start: &Pose, goal: &Pose) {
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

    #[test]
    fn turning_radius_meets_the_force_budget_in_a_steady_turn() {
        let p = PayloadParams::simulation();
        let b = ForceBounds::experiment();
        // Slow: kinematic limit L / tan 60 deg.
        let r1 = min_turning_radius(&p, &b, 1.0).unwrap();
        assert!((r1 - 1.0 / 3f64.sqrt()).abs() < 1e-12);
        for v in [1.0, 3.0, 6.0] {
            let r = min_turning_radius(&p, &b, v).unwrap();
            // Steady turn about (0, R) in the payload frame: the centre of mass at (L/2, 0)
            // accelerates by w^2 (centre - com); yaw balance splits F_y evenly (eq 29).
            let w = v / r;
            let acc = Vector2::new(-p.length / 2.0, r) * w * w;
            let f_total = acc * p.mass;
            let f_ly = f_total.y / 2.0;
            let f_lx = f_total.x;
            assert!(f_ly <= 0.5 * 7.0 + 1e-9, "v {v}: F_Ly {f_ly}");
            assert!(f_lx.abs() <= 0.5 * 2.6 + 1e-9, "v {v}: F_Lx {f_lx}");
            let steer = (p.length / r).atan();
            assert!(steer <= PI / 3.0 + 1e-12);
            // R_min is tight: one of the three limits is active.
            let active = (f_ly - 3.5).abs() < 1e-9
                || (f_lx.abs() - 1.3).abs() < 1e-9
                || (steer - PI / 3.0).abs() < 1e-9;
            assert!(active, "v {v}: no limit active at R = {r}");
        }
        assert!(min_turning_radius(&p, &b, 0.0).is_err());
        assert!(min_turning_radius(&p, &b, f64::NAN).is_err());
        let one_sided = ForceBounds {
            y_min: 1.0,
            ..ForceBounds::experiment()
        };
        assert!(matches!(
            min_turning_radius(&p, &one_sided, 1.0),
            Err(PlanError::InvalidBounds(_))
        ));
    }

    #[test]
    fn dubins_known_lengths() {
        let r = 1.5;
        let o = Pose::new(0.0, 0.0, 0.0);
        let straight = dubins_shortest(&o, &Pose::new(5.0, 0.0, 0.0), r).unwrap();
        assert!((straight.length() - 5.0).abs() < 1e-9);
        let u_left = dubins_shortest(&o, &Pose::new(0.0, 2.0 * r, PI), r).unwrap();
        assert!((u_left.length() - PI * r).abs() < 1e-9);
        let u_right = dubins_shortest(&o, &Pose::new(0.0, -2.0 * r, PI), r).unwrap();
        assert!((u_right.length() - PI * r).abs() < 1e-9);
        let quarter = dubins_shortest(&o, &Pose::new(r, r, PI / 2.0), r).unwrap();
        assert!((quarter.length() - PI * r / 2.0).abs() < 1e-9);
        // Straight then a left U-turn: D + pi R.
        let su = dubins_shortest(&o, &Pose::new(4.0, 2.0 * r, PI), r).unwrap();
        assert!(
            (su.length() - (4.0 + PI * r)).abs() < 1e-9,
            "{}",
            su.length()
        );
        // A sideways shift by 2R needs at least two quarter circles' worth of turning.
        let side = dubins_shortest(&o, &Pose::new(0.0, 4.0 * r, 0.0), r).unwrap();
        assert!(side.length() >= 4.0 * r);
        assert!(dubins_shortest(&o, &o, 0.0).is_none());
    }

    #[test]
    fn every_dubins_word_ends_at_the_goal() {
        let mut s = 7u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut words = [0usize; 6];
        for _ in 0..500 {
            let a = Pose::new(10.0 * rnd() - 5.0, 10.0 * rnd() - 5.0, TAU * rnd());
            let b = Pose::new(10.0 * rnd() - 5.0, 10.0 * rnd() - 5.0, TAU * rnd());
            let r = 0.3 + 2.0 * rnd();
            let all = dubins_all(&a, &b, r);
            assert!(!all.is_empty());
            for p in &all {
                let e = p.sample(p.length());
                assert!(
                    (e.x - b.x).hypot(e.y - b.y) < 1e-7
                        && angle_diff(e.theta, b.theta).abs() < 1e-7,
                    "{:?} misses the goal: {e:?} vs {b:?}",
                    p.word
                );
                words[DubinsWord::ALL.iter().position(|w| *w == p.word).unwrap()] += 1;
            }
            let best = dubins_shortest(&a, &b, r).unwrap();
            assert!(best.length() >= (a.x - b.x).hypot(a.y - b.y) - 1e-9);
        }
        assert!(
            words.iter().all(|&n| n > 0),
            "some word never occurred: {words:?}"
        );
    }

    #[test]
    fn finds_a_path_through_the_maze() {
        let pl = planner(maze(MAZE_PATH), 1.0);
        let start = Pose::new(1.5, 2.0, 0.0);
        let goal = Pose::new(17.0, 12.0, PI / 2.0);
        let t0 = std::time::Instant::now();
        let path = pl.plan(start, goal).unwrap();
        assert!(t0.elapsed().as_secs_f64() < 10.0);
        check_path(&pl, &path, &start, &goal);
        // It has to go through the three gaps (top, bottom, top): far longer than the chord.
        assert!(path.length() > 1.5 * (15.5f64.hypot(10.0)));
        // The same map read from the P2 image plans identically.
        let pgm = OccupancyMap::from_pgm_bytes(
            include_bytes!("../../maps/maze_path.pgm"),
            0.25,
            Vector2::zeros(),
            0.65,
        )
        .unwrap();
        assert_eq!(&pgm, pl.map());
    }

    #[test]
    fn blocked_maze_is_unreachable_at_once() {
        let pl = planner(maze(MAZE_BLOCKED), 1.0);
        let t0 = std::time::Instant::now();
        let e = pl
            .plan(Pose::new(1.5, 2.0, 0.0), Pose::new(17.0, 12.0, PI / 2.0))
            .unwrap_err();
        assert!(
            matches!(e, PlanError::Unreachable { expanded: 0, .. }),
            "{e}"
        );
        assert!(t0.elapsed().as_secs_f64() < 1.0);
    }

    #[test]
    fn turning_around_in_a_narrow_corridor_fails_within_the_budget() {
        // A 2.5 m wide dead-end corridor: the footprint (about 1.1 m across) cannot make a U-turn
        // of radius 0.58 m in it, yet the holonomic heuristic sees the goal behind the start.
        let mut m = OccupancyMap::free(48, 14, 0.25, Vector2::zeros()).unwrap();
        m.add_box(Vector2::new(0.0, 0.0), Vector2::new(12.0, 0.2))
            .unwrap();
        m.add_box(Vector2::new(0.0, 3.3), Vector2::new(12.0, 3.5))
            .unwrap();
        let r = min_turning_radius(
            &PayloadParams::simulation(),
            &ForceBounds::experiment(),
            1.0,
        )
        .unwrap();
        let mut cfg = PlannerConfig::for_radius(r);
        cfg.max_expansions = 3000;
        let pl = HybridAStar::new(m, sim_footprint(), cfg).unwrap();
        let t0 = std::time::Instant::now();
        let e = pl
            .plan(Pose::new(4.0, 1.75, 0.0), Pose::new(3.0, 1.75, PI))
            .unwrap_err();
        match e {
            PlanError::NodeBudgetExhausted { expanded } => assert_eq!(expanded, 3000),
            PlanError::Unreachable { expanded, .. } => assert!(expanded <= 3000),
            other => panic!("unexpected {other}"),
        }
        assert!(t0.elapsed().as_secs_f64() < 10.0);
    }

    #[test]
    fn start_and_goal_collisions_are_reported() {
        let pl = planner(maze(MAZE_PATH), 1.0);
        let ok = Pose::new(1.5, 2.0, 0.0);
        // Bar across the first wall (x = 5 m).
        let bad = Pose::new(4.6, 5.0, 0.0);
        assert!(matches!(
            pl.plan(bad, ok),
            Err(PlanError::StartInCollision { .. })
        ));
        assert!(matches!(
            pl.plan(ok, bad),
            Err(PlanError::GoalInCollision { .. })
        ));
        assert!(matches!(
            pl.plan(ok, Pose::new(30.0, 2.0, 0.0)),
            Err(PlanError::GoalInCollision { .. })
        ));
        let mut cfg = PlannerConfig::for_radius(0.6);
        cfg.step = 0.1;
        assert!(matches!(
            HybridAStar::new(maze(MAZE_PATH), sim_footprint(), cfg),
            Err(PlanError::InvalidParameter { name: "step", .. })
        ));
    }

    #[test]
    fn reference_through_waypoints_stays_clear() {
        let pl = planner(maze(MAZE_PATH), 1.0);
        let start = Pose::new(1.5, 2.0, 0.0);
        let goal = Pose::new(17.0, 12.0, PI / 2.0);
        let path = pl.plan(start, goal).unwrap();
        let wps = path.waypoints(1.0).unwrap();
        for w in wps.windows(2) {
            let d = (w[1] - w[0]).norm();
            assert!(d > 0.4 && d <= 1.6, "waypoint spacing {d}");
        }
        let r = pl.reference(&path, 1.5, 1.0).unwrap();
        assert!(r.min_slack > 0.0);
        assert!((r.minsnap.peak_speed() - 1.0).abs() < 1e-3);
        // Independent check of the clearance on a finer time grid.
        let n = (r.minsnap.duration() / 0.01) as usize;
        for k in 0..=n {
            let s = r.minsnap.sample(k as f64 * 0.01);
            let pose = Pose::new(s.p.x, s.p.y, s.theta);
            assert!(
                pl.is_clear(&pose),
                "t = {} of {}: {pose:?} slack {}",
                s.t,
                r.minsnap.duration(),
                pl.footprint().slack(pl.field(), &pose)
            );
        }
        let plot = pl.plot_data(&path, Some(&r));
        assert_eq!(plot.path.len(), path.poses.len());
        assert_eq!(plot.waypoints.len(), r.waypoints.len());
        assert_eq!(plot.map.occupied.len(), 80 * 60);
    }

    #[test]
    fn replans_around_an_obstacle_that_pops_up() {
        let map = OccupancyMap::from_pgm_bytes(BENCH, 0.05, Vector2::zeros(), 0.65).unwrap();
        let mut pl = planner(map, 1.0);
        let start = Pose::new(2.5, 3.0, 0.0);
        let goal = Pose::new(16.0, 15.0, PI / 2.0);
        let path = pl.plan(start, goal).unwrap();
        check_path(&pl, &path, &start, &goal);
        assert!(pl.first_collision(&path).is_none());
        let mid = path.poses[path.poses.len() / 2];
        pl.add_disc(Vector2::new(mid.x, mid.y), 0.4).unwrap();
        let hit = pl
            .first_collision(&path)
            .expect("the new obstacle sits on the path");
        // Replan from a pose well before the obstacle.
        let from = path.poses[hit.saturating_sub(120)];
        let again = pl.plan(from, goal).unwrap();
        check_path(&pl, &again, &from, &goal);
    }
}
