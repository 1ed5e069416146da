//! The two onboard computers. Each owns one UAV's estimators and controllers and is fed only that
//! UAV's sensors: the leader's `LeaderInputs` (own sensors plus the payload IMU) and the
//! reference; the follower's `FollowerInputs` (own sensors only). Nothing passes between the two
//! stacks except through the physics: the follower stack's methods cannot be handed the reference,
//! the payload IMU or anything of the leader's, because their signatures do not take them, and
//! this crate cannot name the simulator's ground truth at all (`tandemlift-env` without its
//! `world` feature). The one exception is a World with a link (`[link]`, off by default): then
//! the closed loop hands the follower what arrived of the leader's [`messages`], and only that.
//!
//! Each stack has two rates: `outer` (estimators and the payload-level controller, sec. IV-V) and
//! `inner` (the geometric attitude controller, eqs 53-57, on the flight controller's attitude and
//! gyro samples).
//!
//! - [`leader`]: [`LeaderStack`], UKF 1 and 2, backstepping, and its own route replanning;
//! - [`follower`]: [`FollowerStack`], its UKF and the triggered switching and impedance laws;
//! - [`flight`]: the flight controller both share;
//! - [`messages`]: what each stack says over a link, when the World has one;
//! - [`tuning`]: the numbers the paper leaves open (cable loop, attitude loop, UKFs).

pub mod flight;
pub mod follower;
pub mod leader;
pub mod messages;
pub mod tuning;

pub use flight::FlightTelemetry;
pub use follower::{FollowerStack, FollowerTelemetry};
pub use leader::{LeaderStack, LeaderTelemetry};
pub use tuning::{AttitudeGains, CableLoopGains, StackTuning, UkfTuning};

use crate::estimators::uav_force::UavForceConfig;
use nalgebra::{Vector2, Vector3};
use tandemlift_env::QuadParams;

/// How an external command (a learned policy's action) enters a stack's payload-level force.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ForceOverride {
    /// Use the stack's own controller.
    None,
    /// Replace the controller's horizontal force (payload frame of the stack's own estimate) \[N\].
    Replace(Vector2<f64>),
    /// Add to the controller's horizontal force \[N\].
    Residual(Vector2<f64>),
}

impl ForceOverride {
    pub(crate) fn apply(self, own: Vector2<f64>) -> Vector2<f64> {
        match self {
            ForceOverride::None => own,
            ForceOverride::Replace(f) => f,
            ForceOverride::Residual(df) => own + df,
        }
    }
}

/// A level below the payload-level force at which an external command enters a stack's flight
/// controller. Each value is four numbers:
/// - `Acceleration`: the thrust vector's acceleration a = f / m - g e3 (eq 53's f = F + m g e3 +
///   m v'_d over the UAV's mass) along x^B, y^B of the stack's own payload-frame estimate and
///   world z [m/s^2], and a yaw rate [rad/s] that moves the geometric controller's heading psi_d;
///   set at the outer step;
/// - `Ctbr`: the collective thrust T \[N\] and the body rates W_c [rad/s] tracked by the body-rate
///   law [`crate::geometric::GeometricController::rate_moment`]; at every inner step;
/// - `RotorThrusts`: the four rotor thrusts \[N\] (rotor order of `tandemlift_env::rotor`), sent
///   as speed commands w = sqrt(f / k) to the motors; at every inner step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FlightLevel {
    Acceleration,
    Ctbr,
    RotorThrusts,
}

/// How an external command enters a stack at a [`FlightLevel`]; held until changed
/// (`LeaderStack::set_flight_override`, `FollowerStack::set_flight_override`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FlightOverride {
    /// The stack's own commands at every level.
    None,
    /// The command at this level replaces the stack's own.
    Replace(FlightLevel, [f64; 4]),
    /// Added to the stack's own command at this level.
    Residual(FlightLevel, [f64; 4]),
}

impl FlightOverride {
    /// The override's command at `level`, if it acts there: (replace?, values).
    pub(crate) fn at(self, level: FlightLevel) -> Option<(bool, [f64; 4])> {
        match self {
            FlightOverride::Replace(l, v) if l == level => Some((true, v)),
            FlightOverride::Residual(l, v) if l == level => Some((false, v)),
            _ => None,
        }
    }
}

/// Leader UKF 1 and the follower UKF for `quad`, with the stack's tuning.
pub(crate) fn uav_ukf_config(
    quad: &QuadParams,
    gravity: f64,
    tuning: &UkfTuning,
) -> UavForceConfig {
    let mut c = UavForceConfig::for_quad(quad, gravity);
    c.force_process = tuning.force_process;
    c.velocity_process = tuning.uav_velocity_process;
    c
}

pub(crate) fn unit_or(v: &Vector3<f64>, fallback: Vector3<f64>) -> Vector3<f64> {
    let n = v.norm();
    if n > 1e-9 {
        v / n
    } else {
        fallback
    }
}

pub(crate) fn horizontal(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, v.y, 0.0)
}

/// Synthetic sensor inputs the stack tests share.
#[cfg(test)]
pub(crate) mod test_support {
    use nalgebra::{UnitQuaternion, Vector3};
    use tandemlift_env::measurements::{PayloadImuMeasurements, Sample, UavMeasurements};

    pub(crate) const G: f64 = 9.81;

    fn sample<T>(value: T, seq: u64, dt: f64) -> Option<Sample<T>> {
        Some(Sample {
            value,
            stamp: seq as f64 * dt,
            seq,
        })
    }

    /// A UAV at rest at `position`, level and facing `yaw`: the samples of sequence `seq`.
    pub(crate) fn uav_at_rest(
        position: Vector3<f64>,
        yaw: f64,
        seq: u64,
        dt: f64,
    ) -> UavMeasurements {
        UavMeasurements {
            position: sample(position, seq, dt),
            velocity: sample(Vector3::zeros(), seq, dt),
            attitude: sample(UnitQuaternion::from_euler_angles(0.0, 0.0, yaw), seq, dt),
            gyro: sample(Vector3::zeros(), seq, dt),
            accel: sample(Vector3::new(0.0, 0.0, G), seq, dt),
        }
    }

    /// The payload IMU of a bar at rest with heading `yaw`.
    pub(crate) fn payload_at_rest(yaw: f64, seq: u64, dt: f64) -> PayloadImuMeasurements {
        PayloadImuMeasurements {
            orientation: sample(UnitQuaternion::from_euler_angles(0.0, 0.0, yaw), seq, dt),
            gyro: sample(Vector3::zeros(), seq, dt),
            accel: sample(Vector3::new(0.0, 0.0, G), seq, dt),
        }
    }

    /// The rotor speed that holds a UAV of `mass` plus half a payload of `payload_mass`.
    pub(crate) fn hover_speed(mass: f64, payload_mass: f64, motor_constant: f64) -> f64 {
        ((mass + 0.5 * payload_mass) * G / 4.0 / motor_constant).sqrt()
    }
}
