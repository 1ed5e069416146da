//! One UAV's flight controller: the geometric controller (eqs 52-57) on the latest attitude and
//! gyro samples, tracking the thrust-vector command the outer loop sets.

use super::tuning::StackTuning;
use crate::error::BaselineError;
use crate::geometric::{GeometricController, GeometricGains};
use nalgebra::Vector3;
use tandemlift_env::measurements::UavMeasurements;
use tandemlift_env::rotor::Motors;
use tandemlift_env::QuadParams;

/// The flight controller of one UAV: the geometric controller on the latest attitude and gyro
/// samples, tracking the thrust-vector command set by the outer loop.
#[derive(Debug, Clone)]
pub(crate) struct FlightController {
    geo: GeometricController,
    hover_speed: f64,
    pub(crate) force_cmd: Vector3<f64>,
    pub(crate) accel_ff: Vector3<f64>,
    yaw_d: f64,
    thrust_sum: f64,
    thrust_count: usize,
    last_thrust: f64,
    /// The UAV's own model of its motors, driven by the speed commands it sends (see
    /// [`super::UkfTuning::motor_model`]).
    motors: Motors,
    motor_model: bool,
}

impl FlightController {
    /// A flight controller hovering its UAV with half the payload's weight on its cable.
    pub(crate) fn new(
        quad: &QuadParams,
        payload_mass: f64,
        gravity: f64,
        tuning: &StackTuning,
    ) -> Result<Self, BaselineError> {
        let att = &tuning.attitude;
        let force0 = Vector3::new(0.0, 0.0, 0.5 * payload_mass * gravity);
        let hover_thrust = quad.mass * gravity + force0.z;
        let mut geo = GeometricGains::default();
        for i in 0..2 {
            geo.k_r[i] = quad.inertia[i] * att.wn.powi(2);
            geo.k_omega[i] = 2.0 * att.zeta * att.wn * quad.inertia[i];
        }
        geo.rate_feedforward = att.rate_ff;
        Ok(Self {
            geo: GeometricController::new(quad, geo)?,
            hover_speed: (hover_thrust / 4.0 / quad.motor_constant).sqrt(),
            force_cmd: force0,
            accel_ff: Vector3::zeros(),
            yaw_d: 0.0,
            thrust_sum: 0.0,
            thrust_count: 0,
            last_thrust: hover_thrust,
            motors: Motors::new(quad, (hover_thrust / 4.0 / quad.motor_constant).sqrt()),
            motor_model: tuning.ukf.motor_model,
        })
    }

    /// Rotor speed commands; before the first attitude sample, hover speed on every rotor.
    pub(crate) fn step(
        &mut self,
        dt: f64,
        meas: &UavMeasurements,
    ) -> Result<[f64; 4], BaselineError> {
        let (Some(att), Some(gyro)) = (meas.attitude, meas.gyro) else {
            return Ok([self.hover_speed; 4]);
        };
        let out = self.geo.update(
            dt,
            &att.value,
            &gyro.value,
            &self.force_cmd,
            &self.accel_ff,
            self.yaw_d,
        )?;
        let realised = if self.motor_model {
            let f = self.motors.step(dt, out.rotor_speeds);
            self.motors.wrench(f).0
        } else {
            out.thrust
        };
        self.thrust_sum += realised;
        self.thrust_count += 1;
        self.last_thrust = realised;
        Ok(out.rotor_speeds)
    }

    /// Mean thrust since the last call (the estimators' process input): the motor model's
    /// realised thrust, or the commanded one when `motor_model` is off.
    pub(crate) fn take_mean_thrust(&mut self) -> f64 {
        let t = if self.thrust_count > 0 {
            self.thrust_sum / self.thrust_count as f64
        } else {
            self.last_thrust
        };
        self.thrust_sum = 0.0;
        self.thrust_count = 0;
        t
    }
}
