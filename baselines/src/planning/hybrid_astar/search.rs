//! The search (paper sec. VII-A): states are continuous (x, y, theta); the closed set is a grid
//! over (x, y, theta) cells whose first expanded state wins (Dolgov's "hybrid" rule). The
//! heuristic is the max of
//! - the Dubins distance to the goal ignoring obstacles (non-holonomic without obstacles), and
//! - the Dijkstra distance of [`super::heuristic`] (holonomic with obstacles).
//!
//! Every `analytic_every` expansions, and at every expansion within `analytic_range` of the goal,
//! the shortest Dubins path to the exact goal pose is tried; if its footprint is clear along it the
//! search ends there.

use super::heuristic::{HeuristicGrid, Open};
use super::HybridAStar;
use crate::planning::dubins::{angle_diff, arc, dubins_shortest, wrap_2pi, DubinsPath};
use crate::planning::{PlanError, Pose};
use nalgebra::Vector2;
use std::collections::{BinaryHeap, HashMap};
use std::f64::consts::TAU;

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

impl HybridAStar {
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
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use super::super::PlannerConfig;
    use super::*;
    use crate::leader_control::ForceBounds;
    use crate::planning::map::OccupancyMap;
    use crate::planning::turning::min_turning_radius;
    use std::f64::consts::PI;
    use tandemlift_env::params::PayloadParams;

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
            include_bytes!("../../../maps/maze_path.pgm"),
            0.25,
            Vector2::zeros(),
            0.65,
        )
        .unwrap();
        assert_eq!(&pgm, pl.map());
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
