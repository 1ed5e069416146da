//! The holonomic-with-obstacles half of the search's heuristic: an 8-connected Dijkstra distance
//! over a coarse grid of the map computed once from the goal, where a coarse cell is free when
//! some map cell inside it leaves c2's UAV disc clear. A start whose coarse cell this Dijkstra
//! does not reach is reported [`PlanError::Unreachable`] before any search.

use super::HybridAStar;
#[cfg(doc)]
use crate::planning::PlanError;
use crate::planning::Pose;
use nalgebra::Vector2;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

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

/// An entry of a min-heap on `f` (the Dijkstra here and the search's open list).
#[derive(Clone, Copy, PartialEq)]
pub(super) struct Open {
    pub(super) f: f64,
    pub(super) node: usize,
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

impl HybridAStar {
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
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use crate::planning::{PlanError, Pose};
    use std::f64::consts::PI;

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
}
