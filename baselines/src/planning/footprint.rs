//! The planar footprint of the leader-follower system for a pose of c2 (paper sec. VII-A: the
//! planner accounts for "the dimensions of the vehicles").
//!
//! For c2 at (x, y) with bar heading theta, c1 = c2 + L (cos theta, sin theta) (the payload frame
//! of ARCHITECTURE.md). The footprint is the union of
//! - the bar from c2 to c1, a capsule of `bar_radius`;
//! - one disc above each end for its UAV: the rotor disc (arm length + propeller radius) widened
//!   by the cable's lean, since a UAV pulling a horizontal force F_h while holding its share
//!   m_p g / 2 of the weight hangs at angle atan(F_h / (m_p g / 2)) from the vertical, offset
//!   l sin(atan(...)) sideways from its cable's end, in the direction of the force.
//!
//! Every part gets the safety margin. The obstacles of a 2-D map are taken as full-height (walls),
//! so the UAVs' height above the bar does not help.

use super::map::DistanceField;
use super::{PlanError, Pose};
use crate::check::InvalidParameter;
use crate::leader_control::ForceBounds;
use tandemlift_env::params::{PayloadParams, QuadParams};

/// The footprint's geometry \[m\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// L: distance c2 -> c1.
    pub bar_length: f64,
    /// Radius of each UAV's disc about c1 / c2 (rotors plus cable lean).
    pub uav_radius: f64,
    /// Half-width of the bar.
    pub bar_radius: f64,
    /// Extra clearance demanded of every part.
    pub margin: f64,
}

/// Horizontal offset \[m\] of a UAV from its cable's end when the cable of length `cable_length`
/// carries horizontal force `horizontal` and vertical force `vertical` (taut, straight cable).
pub fn cable_lean(cable_length: f64, horizontal: f64, vertical: f64) -> f64 {
    let h = horizontal.abs();
    let n = (h * h + vertical * vertical).sqrt();
    if n > 0.0 {
        cable_length * h / n
    } else {
        0.0
    }
}

impl Footprint {
    /// A footprint from explicit dimensions; all finite, bar length and UAV radius > 0.
    pub fn new(
        bar_length: f64,
        uav_radius: f64,
        bar_radius: f64,
        margin: f64,
    ) -> Result<Self, PlanError> {
        PlanError::positive(&[("bar_length", bar_length), ("uav_radius", uav_radius)])?;
        PlanError::non_negative(&[("bar_radius", bar_radius), ("margin", margin)])?;
        Ok(Self {
            bar_length,
            uav_radius,
            bar_radius,
            margin,
        })
    }

    /// The footprint of a physical system. The UAV disc radius is
    /// `arm_length + propeller_radius + lean`, with the lean of the longer cable at the largest
    /// horizontal force the leader may command, |F| = sqrt(max(|x_min|, x_max)^2 +
    /// max(|y_min|, y_max)^2) from `bounds`, against the vertical share m_p g / 2. The follower's
    /// cable is given the same worst case (its controller drives F_Fx to 0 but its transverse force
    /// is not bounded by anything tighter). A conservative choice: it holds for every force the
    /// clipped leader controller can produce.
    pub fn from_params(
        payload: &PayloadParams,
        quad: &QuadParams,
        bounds: &ForceBounds,
        propeller_radius: f64,
        bar_radius: f64,
        margin: f64,
    ) -> Result<Self, PlanError> {
        PlanError::positive(&[
            ("payload.mass", payload.mass),
            ("payload.length", payload.length),
            ("payload.cable_leader", payload.cable_leader),
            ("payload.cable_follower", payload.cable_follower),
            ("quad.arm_length", quad.arm_length),
        ])?;
        PlanError::non_negative(&[("propeller_radius", propeller_radius)])?;
        bounds
            .validate()
            .map_err(|e| PlanError::InvalidBounds(e.to_string()))?;
        let fx = bounds.x_min.abs().max(bounds.x_max.abs());
        let fy = bounds.y_min.abs().max(bounds.y_max.abs());
        let vertical = payload.mass * super::GRAVITY / 2.0;
        let cable = payload.cable_leader.max(payload.cable_follower);
        let lean = cable_lean(cable, (fx * fx + fy * fy).sqrt(), vertical);
        Self::new(
            payload.length,
            quad.arm_length + propeller_radius + lean,
            bar_radius,
            margin,
        )
    }

    /// c1 for c2 at `pose`.
    pub fn c1(&self, pose: &Pose) -> (f64, f64) {
        (
            pose.x + self.bar_length * pose.theta.cos(),
            pose.y + self.bar_length * pose.theta.sin(),
        )
    }

    /// The clearance c2 alone needs (its UAV disc plus margin): a necessary condition for any
    /// collision-free pose, which the grid heuristic uses.
    pub fn point_radius(&self) -> f64 {
        self.uav_radius + self.margin
    }

    /// Smallest slack \[m\] over the footprint: min over sample points of (clearance - needed
    /// radius). Positive means the pose is collision free by at least the margin. The bar is
    /// sampled at the map resolution; clearances are the lower bounds of
    /// [`DistanceField::clearance`], so a positive slack is a guarantee.
    pub fn slack(&self, field: &DistanceField, pose: &Pose) -> f64 {
        let (c1x, c1y) = self.c1(pose);
        let r_uav = self.uav_radius + self.margin;
        let r_bar = self.bar_radius + self.margin;
        let mut slack =
            (field.clearance(pose.x, pose.y) - r_uav).min(field.clearance(c1x, c1y) - r_uav);
        let n = (self.bar_length / field.resolution()).ceil().max(1.0) as usize;
        for k in 1..n {
            let s = k as f64 / n as f64;
            let (x, y) = (pose.x + s * (c1x - pose.x), pose.y + s * (c1y - pose.y));
            // Points inside a UAV disc are covered by that disc's test already.
            let near_end = (s.min(1.0 - s)) * self.bar_length < r_uav - r_bar;
            if !near_end {
                slack = slack.min(field.clearance(x, y) - r_bar);
            }
        }
        slack
    }

    /// Whether the footprint at `pose` is clear of every obstacle by more than the margin.
    pub fn is_clear(&self, field: &DistanceField, pose: &Pose) -> bool {
        self.is_clear_by(field, pose, 0.0)
    }

    /// Whether the slack at `pose` exceeds `extra` \[m\] (clear by margin + extra).
    pub fn is_clear_by(&self, field: &DistanceField, pose: &Pose, extra: f64) -> bool {
        if !(pose.x.is_finite() && pose.y.is_finite() && pose.theta.is_finite()) {
            return false;
        }
        // Every footprint point lies within L/2 + r of the bar's midpoint, and the true distance
        // is 1-Lipschitz, so enough clearance there proves the whole footprint clear.
        let r = self.uav_radius.max(self.bar_radius) + self.margin + extra;
        let mx = pose.x + 0.5 * self.bar_length * pose.theta.cos();
        let my = pose.y + 0.5 * self.bar_length * pose.theta.sin();
        if field.clearance(mx, my) > 0.5 * self.bar_length + r {
            return true;
        }
        self.slack(field, pose) > extra
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::map::OccupancyMap;
    use nalgebra::Vector2;

    #[test]
    fn lean_and_radius_from_params() {
        // 3-4-5 triangle: horizontal 3, vertical 4 -> sin = 3/5.
        assert!((cable_lean(0.5, 3.0, 4.0) - 0.3).abs() < 1e-12);
        assert_eq!(cable_lean(0.5, 0.0, 0.0), 0.0);
        let p = PayloadParams::experiment();
        let q = QuadParams::rotors_hummingbird();
        let b = ForceBounds::experiment();
        let f = Footprint::from_params(&p, &q, &b, 0.1, 0.02, 0.1).unwrap();
        let fh = (2.6f64.powi(2) + 10.0f64.powi(2)).sqrt();
        let v = 0.5 * 9.81 / 2.0;
        let lean = 0.2 * fh / (fh * fh + v * v).sqrt();
        assert!((f.uav_radius - (0.17 + 0.1 + lean)).abs() < 1e-12);
        assert_eq!(f.bar_length, 1.59);
        assert!(Footprint::new(1.0, 0.3, 0.0, -0.1).is_err());
        assert!(Footprint::new(f64::NAN, 0.3, 0.0, 0.1).is_err());
    }

    #[test]
    fn footprint_sees_obstacles_at_ends_and_along_the_bar() {
        // 10 m x 10 m free map with one small block at (5, 5).
        let mut m = OccupancyMap::free(200, 200, 0.05, Vector2::zeros()).unwrap();
        m.add_box(Vector2::new(4.95, 4.95), Vector2::new(5.05, 5.05))
            .unwrap();
        let df = m.distance_field();
        let f = Footprint::new(2.0, 0.4, 0.05, 0.1).unwrap();
        // Bar passing right over the block: collides.
        assert!(!f.is_clear(&df, &Pose::new(4.0, 5.0, 0.0)));
        // Bar parallel to the block at 0.3 m: the bar needs 0.15, so clear along the middle...
        assert!(f.is_clear(&df, &Pose::new(4.0, 5.3, 0.0)));
        // ...but a UAV disc (0.5 m needed) over the block is not.
        assert!(!f.is_clear(&df, &Pose::new(5.0, 5.3, 0.0)));
        assert!(!f.is_clear(&df, &Pose::new(3.0, 5.3, 0.0)));
        // Far away: clear, and the slack equals the geometric distance minus the radius up to the
        // clearance bound's looseness (3 half-diagonals).
        let pose = Pose::new(2.0, 2.0, 0.0);
        let s = f.slack(&df, &pose);
        assert!(f.is_clear(&df, &pose));
        // The nearest footprint part to the block is c1's disc at (4, 2): compare with the exact
        // distance to the occupied squares.
        let mut truth = f64::INFINITY;
        for j in 0..200 {
            for i in 0..200 {
                if m.is_occupied_cell(i, j) {
                    let c = m.cell_center(i, j);
                    let dx = ((c.x - 4.0).abs() - 0.025).max(0.0);
                    let dy = ((c.y - 2.0).abs() - 0.025).max(0.0);
                    truth = truth.min((dx * dx + dy * dy).sqrt());
                }
            }
        }
        // The map's border counts as an obstacle too: both discs are 2 m from it.
        let truth = truth.min(2.0) - 0.5;
        assert!(
            s <= truth + 1e-9 && s >= truth - 1.5 * 0.05 * 2f64.sqrt() - 1e-9,
            "slack {s} vs {truth}"
        );
        // Leaving the map collides.
        assert!(!f.is_clear(&df, &Pose::new(9.0, 5.0, 0.0)));
        assert!(!f.is_clear(&df, &Pose::new(f64::NAN, 5.0, 0.0)));
    }
}
