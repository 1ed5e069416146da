//! Ablation only: the estimates the stacks would get from perfect estimators, read off the
//! simulator's ground truth. `ClosedLoop::use_true_estimates` hands them to the stacks in place
//! of the three UKFs (sec. IV), which separates the estimators' share of the tracking error from
//! that of the controllers and the plant. Nothing on the baseline's default path uses this.

use tandemlift_baselines::estimators::payload::PayloadEstimate;
use tandemlift_baselines::estimators::uav_force::UavForceEstimate;
use tandemlift_env::truth::{GroundTruth, UavId};

/// What UKF 1 (leader) or the follower UKF estimates, exactly: the UAV's state and the force its
/// cable exerts on the payload. Unlike a UKF's force, it leaves out the disturbance forces.
pub fn uav_estimate(truth: &GroundTruth, id: UavId) -> UavForceEstimate {
    let body = truth.uav(id);
    UavForceEstimate {
        position: body.position,
        velocity: body.velocity,
        force: truth.cable(id).force_on_payload,
        attitude: body.orientation,
        body_rates: body.body_rates(),
    }
}

/// What UKF 2 and eqs 38-39 estimate, exactly. a_c1 is the bar's centre acceleration and w' is
/// 0: the truth carries no angular acceleration, and the leader's control law reads neither.
pub fn payload_estimate(truth: &GroundTruth) -> PayloadEstimate {
    let theta = truth.payload_yaw();
    let x_b = nalgebra::Vector3::new(theta.cos(), theta.sin(), 0.0);
    PayloadEstimate {
        p_c1: truth.c1_position,
        v_c1: truth.c1_velocity,
        a_c1: truth.payload.acceleration,
        follower_force: truth.follower_cable.force_on_payload,
        theta,
        omega: truth.payload_yaw_rate(),
        omega_dot: 0.0,
        p_c2: truth.c2_position,
        v: truth.c1_velocity.dot(&x_b),
        v_c2: truth.c2_velocity,
    }
}
