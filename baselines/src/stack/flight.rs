//! One UAV's flight controller: the geometric controller (eqs 52-57) on the latest attitude and
//! gyro samples, tracking the thrust-vector command the outer loop sets, and the hooks through
//! which an external command replaces or adds to its own at a level below the payload force
//! ([`FlightOverride`]).

use super::tuning::StackTuning;
use super::{FlightLevel, FlightOverride};
use crate::error::BaselineError;
use crate::geometric::{GeometricController, GeometricGains};
use nalgebra::{UnitQuaternion, Vector3};
use tandemlift_env::measurements::UavMeasurements;
use tandemlift_env::rotor::{rotor_speed_commands, Motors};
use tandemlift_env::QuadParams;

/// What the flight controller knows and commanded, at every level: its own sensor samples and
/// motor model, and its own command at each [`FlightLevel`] (what a zero residual flies).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlightTelemetry {
    /// The attitude sample of the last inner step (None before the first).
    pub attitude: Option<UnitQuaternion<f64>>,
    /// The gyro sample of the last inner step, body frame [rad/s].
    pub body_rates: Option<Vector3<f64>>,
    /// The UAV's own model of its rotor speeds: its speed commands through first-order motors
    /// with its nominal time constants (it has no rotor-speed sensor) [rad/s].
    pub rotor_speeds: [f64; 4],
    /// Its own acceleration-level command of the last outer step: a = F / m + v'_d along x^B,
    /// y^B of its payload-frame estimate and world z [m/s^2], and its yaw rate (0: it holds
    /// psi_d) [rad/s]. Zeros before its estimators have a first estimate.
    pub acceleration: [f64; 4],
    /// Its own collective thrust \[N\] and body-rate command W_c [rad/s] of the last inner step.
    pub ctbr: [f64; 4],
    /// Its own rotor thrusts k w^2 of the last inner step \[N\].
    pub rotor_thrusts: [f64; 4],
}

/// The flight controller of one UAV: the geometric controller on the latest attitude and gyro
/// samples, tracking the thrust-vector command set by the outer loop.
#[derive(Debug, Clone)]
pub(crate) struct FlightController {
    geo: GeometricController,
    quad: QuadParams,
    hover_speed: f64,
    force_cmd: Vector3<f64>,
    accel_ff: Vector3<f64>,
    yaw_d: f64,
    /// The yaw rate psi_d moves at [rad/s]: 0 unless an acceleration-level command sets one.
    yaw_rate: f64,
    thrust_sum: f64,
    thrust_count: usize,
    last_thrust: f64,
    /// The UAV's own model of its motors, driven by the speed commands it sends (see
    /// [`super::UkfTuning::motor_model`]).
    motors: Motors,
    motor_model: bool,
    pub(crate) flight: FlightOverride,
    telemetry: FlightTelemetry,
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
        let hover_speed = (hover_thrust / 4.0 / quad.motor_constant).sqrt();
        Ok(Self {
            geo: GeometricController::new(quad, geo)?,
            quad: quad.clone(),
            hover_speed,
            force_cmd: force0,
            accel_ff: Vector3::zeros(),
            yaw_d: 0.0,
            yaw_rate: 0.0,
            thrust_sum: 0.0,
            thrust_count: 0,
            last_thrust: hover_thrust,
            motors: Motors::new(quad, hover_speed),
            motor_model: tuning.ukf.motor_model,
            flight: FlightOverride::None,
            telemetry: FlightTelemetry {
                rotor_speeds: [hover_speed; 4],
                ..FlightTelemetry::default()
            },
        })
    }

    pub(crate) fn telemetry(&self) -> &FlightTelemetry {
        &self.telemetry
    }

    /// The outer loop's command: the force `force` the cable should exert on the payload and the
    /// acceleration `accel` (both world), in the payload frame (`x_b`, `y_b`) of the stack's
    /// estimate; an acceleration-level override replaces or adds to the acceleration they ask.
    pub(crate) fn set_command(
        &mut self,
        force: Vector3<f64>,
        accel: Vector3<f64>,
        x_b: &Vector3<f64>,
        y_b: &Vector3<f64>,
    ) {
        let m = self.quad.mass;
        let own = force / m + accel;
        self.telemetry.acceleration = [own.dot(x_b), own.dot(y_b), own.z, 0.0];
        let world = |c: &[f64; 4]| x_b * c[0] + y_b * c[1] + Vector3::z() * c[2];
        match self.flight.at(FlightLevel::Acceleration) {
            // f = m a + m g e3: the commanded acceleration is the whole thrust vector's.
            Some((true, c)) => {
                self.force_cmd = world(&c) * m;
                self.accel_ff = Vector3::zeros();
                self.yaw_rate = c[3];
            }
            Some((false, d)) => {
                self.force_cmd = force;
                self.accel_ff = accel + world(&d);
                self.yaw_rate = d[3];
            }
            None => {
                self.force_cmd = force;
                self.accel_ff = accel;
                self.yaw_rate = 0.0;
            }
        }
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
        self.yaw_d += self.yaw_rate * dt;
        let out = self.geo.update(
            dt,
            &att.value,
            &gyro.value,
            &self.force_cmd,
            &self.accel_ff,
            self.yaw_d,
        )?;
        let k = self.quad.motor_constant;
        let own_thrusts = out.rotor_speeds.map(|w| k * w * w);
        let rc = out.rates_cmd;
        self.telemetry.attitude = Some(att.value);
        self.telemetry.body_rates = Some(gyro.value);
        self.telemetry.ctbr = [out.thrust, rc.x, rc.y, rc.z];
        self.telemetry.rotor_thrusts = own_thrusts;
        // The thrust the stack believes it sends, for its estimators when it has no motor model.
        let (speeds, thrust) = if let Some((replace, c)) = self.flight.at(FlightLevel::Ctbr) {
            let rates = Vector3::new(c[1], c[2], c[3]);
            let (t, moment) = if replace {
                (c[0].max(0.0), self.geo.rate_moment(&gyro.value, &rates))
            } else {
                // Eq 54 is linear in W_c through -k_W (W - W_c): a rate residual adds k_W dW.
                let k_w = Vector3::from(self.geo.gains().k_omega);
                (
                    (out.thrust + c[0]).max(0.0),
                    out.moment + k_w.component_mul(&rates),
                )
            };
            (rotor_speed_commands(&self.quad, t, &moment), t)
        } else if let Some((replace, c)) = self.flight.at(FlightLevel::RotorThrusts) {
            let f_max = self.quad.max_rotor_thrust();
            let mut w = [0.0; 4];
            for i in 0..4 {
                w[i] = if replace {
                    (c[i].clamp(0.0, f_max) / k).sqrt()
                } else if out.rotor_speeds[i] > 0.0 {
                    // w sqrt(1 + df / (k w^2)) is the speed of thrust k w^2 + df, and exactly w
                    // for df = 0; the motors saturate the speed at their maximum.
                    let w0 = out.rotor_speeds[i];
                    w0 * (1.0 + c[i] / (k * w0 * w0)).max(0.0).sqrt()
                } else {
                    (c[i].max(0.0) / k).sqrt()
                };
            }
            let t = if replace {
                w.iter().map(|w| k * w * w).sum()
            } else {
                out.thrust + c.iter().sum::<f64>()
            };
            (w, t)
        } else {
            (out.rotor_speeds, out.thrust)
        };
        let modelled = self.motors.step(dt, speeds);
        self.telemetry.rotor_speeds = self.motors.speeds();
        let realised = if self.motor_model {
            self.motors.wrench(modelled).0
        } else {
            thrust
        };
        self.thrust_sum += realised;
        self.thrust_count += 1;
        self.last_thrust = realised;
        Ok(speeds)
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
