//! The hand-over of a path to the minimum-snap generator (sec. VII-B, eqs 73-74): waypoints
//! about a spacing apart along the path, and the minimum-snap reference through them, sampled
//! with the footprint and refined until it keeps the margin.

use super::search::Path;
use super::HybridAStar;
use crate::check::InvalidParameter;
use crate::minsnap::MinSnap;
use crate::planning::{PlanError, Pose};
use crate::reference::Reference;
use nalgebra::Vector2;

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

/// Refinement rounds of [`HybridAStar::reference`] before it reports a collision.
const MAX_REFINEMENTS: usize = 6;

impl Path {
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
}

impl HybridAStar {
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
}

#[cfg(test)]
mod tests {
    use super::super::test_support::*;
    use crate::planning::Pose;
    use crate::reference::Reference;
    use std::f64::consts::PI;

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
    }
}
