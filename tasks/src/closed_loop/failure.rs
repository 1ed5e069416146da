//! When a run has failed: the limits, and the check of the true system against them.

use super::ClosedLoop;
use nalgebra::{Vector2, Vector3};
use tandemlift_env::UavId;

/// Limits past which a run is ended as failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FailureLimits {
    /// Distance of c2 from its reference [m].
    pub max_tracking_error: f64,
    /// Time a cable may stay slack without interruption [s].
    pub max_slack_time: f64,
    /// Tilt of a UAV's thrust axis from vertical [rad].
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

impl ClosedLoop {
    /// The run's failure at the current instant, if any: a crash, non-finite state, a collision,
    /// c2 too far from its reference, excessive tilt or a cable slack too long.
    pub(super) fn check_failure(&mut self) -> Option<String> {
        let truth = *self.sim.truth();
        let t = truth.time;
        if truth.crashed {
            return Some(format!("crash: a body reached the ground at t = {t:.2} s"));
        }
        let finite = [truth.leader, truth.follower, truth.payload]
            .iter()
            .all(|b| {
                b.position
                    .iter()
                    .chain(b.velocity.iter())
                    .all(|x| x.is_finite())
            });
        if !finite {
            return Some(format!("diverged: non-finite state at t = {t:.2} s"));
        }
        if let Some(w) = self.world.as_mut() {
            if let Some(what) = w.collision(&truth) {
                return Some(format!("collision: {what} at t = {t:.2} s"));
            }
            if t >= self.leader.reference_end() {
                let goal = Vector2::new(w.spec.goal.x, w.spec.goal.y);
                let d = (truth.c2_position.xy() - goal).norm();
                w.closest_after_arrival = w.closest_after_arrival.min(d);
            }
        }
        let r = self.leader.reference_at(t);
        let err = (r.p - truth.c2_position.xy()).norm();
        if err > self.limits.max_tracking_error {
            return Some(format!(
                "diverged: c2 is {err:.2} m from its reference at t = {t:.2} s"
            ));
        }
        for (i, id) in UavId::BOTH.iter().enumerate() {
            let tilt = (truth.uav(*id).orientation * Vector3::z())
                .z
                .clamp(-1.0, 1.0)
                .acos();
            if tilt > self.limits.max_tilt {
                return Some(format!(
                    "excessive tilt: {} at {:.0} deg at t = {t:.2} s",
                    id.name(),
                    tilt.to_degrees()
                ));
            }
            if truth.cable(*id).slack {
                let since = *self.slack_since[i].get_or_insert(t);
                if t - since > self.limits.max_slack_time {
                    return Some(format!(
                        "{} cable slack for more than {} s at t = {t:.2} s",
                        id.name(),
                        self.limits.max_slack_time
                    ));
                }
            } else {
                self.slack_since[i] = None;
            }
        }
        None
    }
}
