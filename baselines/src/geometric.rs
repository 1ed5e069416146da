//! Low-level geometric tracking controller on SE(3) for one UAV (paper sec. V-C, eqs 52-57; Lee,
//! Leok, McClamroch 2010, "Geometric tracking control of a quadrotor UAV on SE(3)").
//!
//! The UAV obeys m v' = T R e3 - F - m g e3 (eq 52), with F the force its cable exerts on the
//! payload (the UAV feels -F). To realise the acceleration v'_d while pulling the payload with F, the
//! thrust vector must be f = F + m g e3 + m v'_d. The controller turns f into
//!
//! - a desired attitude R_d = [b1_d, b2_d, b3_d]: b3_d = f / |f| (tilt-limited), b1_d from the desired
//!   yaw by Lee's construction b2_d = b3_d x b1_c / |b3_d x b1_c|, b1_d = b2_d x b3_d with
//!   b1_c = [cos psi_d, sin psi_d, 0];
//! - the thrust T = f . R e3 (eq 53), clamped at zero (rotors cannot push);
//! - the moment (eq 54 in Lee's sign convention)
//!   M = -k_R e_R - k_W e_W + W x J W - J (hat(W) R^T R_d W_d - R^T R_d W_d'),
//!   with e_R = 1/2 vee(R_d^T R - R^T R_d) and e_W = W - R^T R_d W_d exactly as the paper defines
//!   them (eq 55). The paper prints "+k_e e_R + k_W e_W" with positive gains; with these error
//!   definitions that is positive feedback, so the minus signs of Lee 2010 are used (equivalently,
//!   the paper's gains are the negatives of ours);
//! - rotor speed commands through the allocation of eqs 56-57
//!   ([`tandemlift_env::rotor::rotor_speed_commands`]).
//!
//! W_d and W_d' are not given by the force controllers (they output F only), so they are obtained
//! by differentiating R_d between calls: W_d = vee(log(R_d,prev^T R_d)) / dt, then a first-order low
//! pass, and W_d' as the low-passed difference of the filtered W_d; both clamped. The force inputs
//! come from UKFs and are noisy, so this feed-forward can be switched off
//! ([`GeometricGains::rate_feedforward`]), in which case W_d = W_d' = 0.

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use tandemlift_env::params::QuadParams;
use tandemlift_env::rotor::rotor_speed_commands;
use tandemlift_env::EnvError;
use thiserror::Error;

/// Gravity [m/s^2] (workspace convention).
const G: f64 = 9.81;
/// A thrust vector shorter than this fraction of m g carries no direction; b3_d is then held.
const MIN_FORCE_FRACTION: f64 = 1e-6;

/// Why the geometric controller rejects a parameter or an input.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GeometricError {
    /// Invalid UAV parameters.
    #[error("invalid UAV parameters: {0}")]
    Params(#[from] EnvError),
    /// A gain or limit that must be finite and strictly positive is not.
    #[error("invalid gain `{field}` = {value}: must be finite and > 0")]
    Gain { field: &'static str, value: f64 },
    /// An input with a NaN or infinite component.
    #[error("invalid input `{field}`: must be finite")]
    NonFinite { field: &'static str },
    /// A time step that is not finite and positive.
    #[error("time step dt = {0}: must be finite and > 0")]
    TimeStep(f64),
}

/// Gains and limits of the geometric controller (eqs 53-55).
///
/// Defaults, for the RotorS hummingbird (J = diag(0.007, 0.007, 0.012) kg m^2) commanded at 500 Hz
/// through motors with a 12.5 ms time constant: k_R = (0.7, 0.7, 0.15) N m, k_W = (0.1, 0.1, 0.07)
/// N m s. Roll and pitch are RotorS's own hummingbird attitude gains (its Lee controller's
/// `attitude_gain` / `angular_rate_gain`, whose inertia normalisation cancels to these moments):
/// linearised, J th'' = -k_R th - k_W th' gives w_n = 10 rad/s, damping 0.71, an order of magnitude
/// below the motor bandwidth (80 rad/s) and the 500 Hz rate. Yaw is faster than RotorS's (0.035,
/// 0.025 gives w_n 1.7 rad/s) so a 90 degree heading error settles within 2 s: w_n = 3.5 rad/s,
/// damping 0.82; yaw authority (drag torque, moment constant 0.016 m) is small, so not faster.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometricGains {
    /// Attitude gains k_R per body axis [N m].
    pub k_r: [f64; 3],
    /// Angular-rate gains k_W per body axis [N m s].
    pub k_omega: [f64; 3],
    /// Largest angle between b3_d and e3 \[rad\]; default 35 deg. Larger tilts are rotated back onto
    /// the cone, keeping the horizontal direction of the thrust vector. Must be below 90 deg so the
    /// yaw construction of b1_d never degenerates.
    pub tilt_max: f64,
    /// Estimate W_d and W_d' from R_d between calls (true) or use zero (false). Default true.
    pub rate_feedforward: bool,
    /// Time constant of the low-pass filters on W_d and W_d' \[s\]; default 0.04 s: 20 samples at
    /// 500 Hz to smooth the noise of the UKF force estimates, yet faster than the roll/pitch loop
    /// (1 / w_n = 0.1 s).
    pub feedforward_time_constant: f64,
    /// Clamp on |W_d| [rad/s]; default 10.
    pub max_rate_ff: f64,
    /// Clamp on |W_d'| [rad/s^2]; default 100.
    pub max_accel_ff: f64,
}

impl Default for GeometricGains {
    fn default() -> Self {
        Self {
            k_r: [0.7, 0.7, 0.15],
            k_omega: [0.1, 0.1, 0.07],
            tilt_max: 35f64.to_radians(),
            rate_feedforward: true,
            feedforward_time_constant: 0.04,
            max_rate_ff: 10.0,
            max_accel_ff: 100.0,
        }
    }
}

impl GeometricGains {
    /// Checks every gain and limit.
    pub fn validate(&self) -> Result<(), GeometricError> {
        let pos = |field: &'static str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(GeometricError::Gain { field, value })
            }
        };
        for (f, v) in ["k_r.x", "k_r.y", "k_r.z"].iter().zip(self.k_r) {
            pos(f, v)?;
        }
        for (f, v) in ["k_omega.x", "k_omega.y", "k_omega.z"]
            .iter()
            .zip(self.k_omega)
        {
            pos(f, v)?;
        }
        pos("tilt_max", self.tilt_max)?;
        if self.tilt_max >= std::f64::consts::FRAC_PI_2 {
            return Err(GeometricError::Gain {
                field: "tilt_max",
                value: self.tilt_max,
            });
        }
        pos("feedforward_time_constant", self.feedforward_time_constant)?;
        pos("max_rate_ff", self.max_rate_ff)?;
        pos("max_accel_ff", self.max_accel_ff)?;
        Ok(())
    }
}

/// One step of the geometric controller (eqs 53-57).
#[derive(Debug, Clone, PartialEq)]
pub struct GeometricOutput {
    /// Total thrust T along body z (eq 53), clamped at zero \[N\].
    pub thrust: f64,
    /// Body-frame moment M (eq 54) [N m].
    pub moment: Vector3<f64>,
    /// Rotor speed commands [rad/s] (eqs 56-57), rotor order of `tandemlift_env::rotor`.
    pub rotor_speeds: [f64; 4],
    /// Desired attitude R_d.
    pub r_d: Rotation3<f64>,
    /// The thrust vector f = F + m g e3 + m v'_d (world) \[N\].
    pub force_cmd: Vector3<f64>,
    /// Whether the tilt limit moved b3_d away from f / |f|.
    pub tilt_limited: bool,
    /// Desired body rate W_d and its derivative used in the feed-forward terms.
    pub omega_d: Vector3<f64>,
    pub omega_d_dot: Vector3<f64>,
    /// Attitude error e_R (eq 55).
    pub e_r: Vector3<f64>,
    /// Angular-rate error e_W (eq 55) [rad/s].
    pub e_w: Vector3<f64>,
    /// The body rates W_c the moment's rate term tracks: eq 54 is the body-rate law of
    /// [`GeometricController::rate_moment`] with W_c = R^T R_d W_d - k_R / k_W e_R (per axis),
    /// plus the feed-forward -J (hat(W) R^T R_d W_d - R^T R_d W_d') [rad/s].
    pub rates_cmd: Vector3<f64>,
    /// Attitude error function Psi = 1/2 tr(I - R_d^T R) (Lee 2010), 0 at R = R_d, 2 at 180 deg.
    pub psi: f64,
}

/// The geometric SE(3) controller of one UAV (eqs 53-57), with the state of its feed-forward filter.
#[derive(Debug, Clone)]
pub struct GeometricController {
    quad: QuadParams,
    inertia: Matrix3<f64>,
    gains: GeometricGains,
    prev_r_d: Option<Rotation3<f64>>,
    prev_b3_d: Vector3<f64>,
    omega_d: Vector3<f64>,
    omega_d_dot: Vector3<f64>,
}

fn vee(s: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(s[(2, 1)], s[(0, 2)], s[(1, 0)])
}

fn clamp_norm(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > max {
        v * (max / n)
    } else {
        v
    }
}

fn finite3(field: &'static str, v: &Vector3<f64>) -> Result<(), GeometricError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(GeometricError::NonFinite { field })
    }
}

impl GeometricController {
    /// A controller for the UAV `quad` (mass and inertia are used, and the rotor layout for eq 56).
    pub fn new(quad: &QuadParams, gains: GeometricGains) -> Result<Self, GeometricError> {
        quad.validate("quad")?;
        gains.validate()?;
        Ok(Self {
            quad: quad.clone(),
            inertia: Matrix3::from_diagonal(&Vector3::from(quad.inertia)),
            gains,
            prev_r_d: None,
            prev_b3_d: Vector3::z(),
            omega_d: Vector3::zeros(),
            omega_d_dot: Vector3::zeros(),
        })
    }

    /// The gains in use.
    pub fn gains(&self) -> &GeometricGains {
        &self.gains
    }

    /// Forgets the previous R_d and the feed-forward filter state (e.g. after a reset of the run).
    pub fn reset(&mut self) {
        self.prev_r_d = None;
        self.prev_b3_d = Vector3::z();
        self.omega_d = Vector3::zeros();
        self.omega_d_dot = Vector3::zeros();
    }

    /// The desired thrust axis b3_d for the thrust vector f, tilt-limited, and whether it was limited.
    fn thrust_axis(&self, f: &Vector3<f64>) -> (Vector3<f64>, bool) {
        let norm = f.norm();
        if norm < MIN_FORCE_FRACTION * self.quad.mass * G {
            return (self.prev_b3_d, false);
        }
        let b3 = f / norm;
        let cos_max = self.gains.tilt_max.cos();
        if b3.z >= cos_max {
            return (b3, false);
        }
        let h = Vector3::new(b3.x, b3.y, 0.0);
        let hn = h.norm();
        if hn < 1e-12 {
            // Straight down: no horizontal direction to keep; level is the safe choice.
            return (Vector3::z(), true);
        }
        let s = self.gains.tilt_max.sin();
        (Vector3::new(s * h.x / hn, s * h.y / hn, cos_max), true)
    }

    /// One control step (eqs 53-57).
    ///
    /// `dt` is the time since the previous call \[s\] (used only by the W_d feed-forward),
    /// `attitude` the UAV's attitude R (body to world), `body_rates` W in the body frame [rad/s],
    /// `force_on_payload` F, the force the UAV's cable must exert on the payload (world) \[N\],
    /// `accel_ff` the feed-forward acceleration v'_d of the UAV (world) [m/s^2], `yaw_d` psi_d \[rad\].
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        dt: f64,
        attitude: &UnitQuaternion<f64>,
        body_rates: &Vector3<f64>,
        force_on_payload: &Vector3<f64>,
        accel_ff: &Vector3<f64>,
        yaw_d: f64,
    ) -> Result<GeometricOutput, GeometricError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(GeometricError::TimeStep(dt));
        }
        if !attitude.coords.iter().all(|x| x.is_finite()) {
            return Err(GeometricError::NonFinite { field: "attitude" });
        }
        finite3("body_rates", body_rates)?;
        finite3("force_on_payload", force_on_payload)?;
        finite3("accel_ff", accel_ff)?;
        if !yaw_d.is_finite() {
            return Err(GeometricError::NonFinite { field: "yaw_d" });
        }

        let m = self.quad.mass;
        let f = force_on_payload + Vector3::new(0.0, 0.0, m * G) + accel_ff * m;
        let (b3_d, tilt_limited) = self.thrust_axis(&f);
        let b1_c = Vector3::new(yaw_d.cos(), yaw_d.sin(), 0.0);
        // |b3_d x b1_c| >= cos(tilt_max) > 0 because b1_c is horizontal and b3_d within the cone.
        let b2_d = b3_d.cross(&b1_c).normalize();
        let b1_d = b2_d.cross(&b3_d);
        let r_d = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[b1_d, b2_d, b3_d]));

        if self.gains.rate_feedforward {
            if let Some(prev) = self.prev_r_d {
                let raw = (prev.inverse() * r_d).scaled_axis() / dt;
                let alpha = dt / (self.gains.feedforward_time_constant + dt);
                let old = self.omega_d;
                self.omega_d = clamp_norm(
                    self.omega_d + (raw - self.omega_d) * alpha,
                    self.gains.max_rate_ff,
                );
                let raw_dot = (self.omega_d - old) / dt;
                self.omega_d_dot = clamp_norm(
                    self.omega_d_dot + (raw_dot - self.omega_d_dot) * alpha,
                    self.gains.max_accel_ff,
                );
            }
        } else {
            self.omega_d = Vector3::zeros();
            self.omega_d_dot = Vector3::zeros();
        }
        self.prev_r_d = Some(r_d);
        self.prev_b3_d = b3_d;

        let r = attitude.to_rotation_matrix().into_inner();
        let rd = r_d.matrix();
        let rt_rd = r.transpose() * rd;
        let e_r = 0.5 * vee(&(rd.transpose() * r - rt_rd));
        let omega_d_body = rt_rd * self.omega_d;
        let e_w = body_rates - omega_d_body;
        let j = &self.inertia;
        let k_r = Vector3::from(self.gains.k_r);
        let k_w = Vector3::from(self.gains.k_omega);
        let moment = -k_r.component_mul(&e_r) - k_w.component_mul(&e_w)
            + body_rates.cross(&(j * body_rates))
            - j * (body_rates.cross(&omega_d_body) - rt_rd * self.omega_d_dot);
        let thrust = f.dot(&(r * Vector3::z())).max(0.0);
        let rotor_speeds = rotor_speed_commands(&self.quad, thrust, &moment);
        let rates_cmd = omega_d_body - k_r.component_div(&k_w).component_mul(&e_r);
        let psi = 0.5 * (3.0 - (rd.transpose() * r).trace());

        Ok(GeometricOutput {
            thrust,
            moment,
            rotor_speeds,
            r_d,
            force_cmd: f,
            tilt_limited,
            omega_d: self.omega_d,
            omega_d_dot: self.omega_d_dot,
            e_r,
            e_w,
            psi,
            rates_cmd,
        })
    }

    /// The body-rate law inside eq 54: M = -k_W (W - W_c) + W x J W, the moment that tracks the
    /// body rates `rates_cmd` W_c [rad/s] with the attitude loop's rate gains (no attitude term,
    /// no feed-forward); `body_rates` W from the gyro.
    pub fn rate_moment(&self, body_rates: &Vector3<f64>, rates_cmd: &Vector3<f64>) -> Vector3<f64> {
        let k_w = Vector3::from(self.gains.k_omega);
        -k_w.component_mul(&(body_rates - rates_cmd))
            + body_rates.cross(&(self.inertia * body_rates))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tandemlift_env::rotor::allocation_matrix;

    const M_P: f64 = 0.5;

    fn hover_force() -> Vector3<f64> {
        Vector3::new(0.0, 0.0, M_P * G / 2.0)
    }

    /// Ideal rigid-body attitude dynamics J W' = M - W x J W, R' = R hat(W) (no motors, no delay
    /// besides the zero-order hold of the controller).
    struct RigidBody {
        q: UnitQuaternion<f64>,
        w: Vector3<f64>,
        j: Matrix3<f64>,
    }

    impl RigidBody {
        fn step(&mut self, m: &Vector3<f64>, dt: f64) {
            let jinv = self.j.try_inverse().unwrap();
            let f = |w: Vector3<f64>| jinv * (m - w.cross(&(self.j * w)));
            let k1 = f(self.w);
            let k2 = f(self.w + k1 * (dt / 2.0));
            let k3 = f(self.w + k2 * (dt / 2.0));
            let k4 = f(self.w + k3 * dt);
            let w_new = self.w + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
            let w_mid = (self.w + w_new) * 0.5;
            self.q *= UnitQuaternion::from_scaled_axis(w_mid * dt);
            self.w = w_new;
        }
    }

    fn body(quad: &QuadParams, q0: UnitQuaternion<f64>) -> RigidBody {
        RigidBody {
            q: q0,
            w: Vector3::zeros(),
            j: Matrix3::from_diagonal(&Vector3::from(quad.inertia)),
        }
    }

    /// Runs the controller at 500 Hz on the rigid body (0.1 ms integration steps) toward level
    /// hover with yaw 0; returns the attitude error angle [rad] at each control step.
    fn recover(q0: UnitQuaternion<f64>, seconds: f64) -> Vec<f64> {
        let quad = QuadParams::default();
        let mut ctl = GeometricController::new(&quad, GeometricGains::default()).unwrap();
        let mut rb = body(&quad, q0);
        let mut angles = Vec::new();
        let steps = (seconds / 0.002).round() as usize;
        for _ in 0..steps {
            let out = ctl
                .update(0.002, &rb.q, &rb.w, &hover_force(), &Vector3::zeros(), 0.0)
                .unwrap();
            let err = UnitQuaternion::from_rotation_matrix(&out.r_d).angle_to(&rb.q);
            angles.push(err);
            for _ in 0..20 {
                rb.step(&out.moment, 1e-4);
            }
        }
        angles
    }

    #[test]
    fn recovers_from_90_and_170_degree_attitude_errors_within_2_s() {
        let cases = [
            (Vector3::new(1.0, 1.0, 0.5), 90f64),
            (Vector3::new(1.0, 0.0, 0.0), 170.0),
            (Vector3::new(0.3, -1.0, 0.0), 170.0),
            (Vector3::new(0.0, 0.0, 1.0), 90.0),
        ];
        for (axis, deg) in cases {
            let q0 = UnitQuaternion::from_scaled_axis(axis.normalize() * deg.to_radians());
            let angles = recover(q0, 2.0);
            assert!((angles[0] - deg.to_radians()).abs() < 1e-9);
            let last = *angles.last().unwrap();
            assert!(
                last < 1f64.to_radians(),
                "{deg} deg about {axis:?}: {} deg after 2 s",
                last.to_degrees()
            );
        }
    }

    #[test]
    fn default_gains_settle_through_lagging_saturating_motors_at_500_hz() {
        // The tuning target: 500 Hz commands, first-order motors (12.5 ms up, 25 ms down) with
        // speed saturation, 1 ms plant steps. A 60 deg tilt plus 45 deg yaw error must settle
        // below 1 deg in 2 s and stay there (no limit cycle from the motor lag).
        use tandemlift_env::rotor::Motors;
        let quad = QuadParams::default();
        let mut ctl = GeometricController::new(&quad, GeometricGains::default()).unwrap();
        let q0 = UnitQuaternion::from_euler_angles(60f64.to_radians(), 0.0, 45f64.to_radians());
        let mut rb = body(&quad, q0);
        let hover = ((quad.mass + M_P / 2.0) * G / 4.0 / quad.motor_constant).sqrt();
        let mut motors = Motors::new(&quad, hover);
        let mut cmd = [hover; 4];
        let mut worst_late: f64 = 0.0;
        for step in 0..3000 {
            if step % 2 == 0 {
                let out = ctl
                    .update(0.002, &rb.q, &rb.w, &hover_force(), &Vector3::zeros(), 0.0)
                    .unwrap();
                cmd = out.rotor_speeds;
                let err = UnitQuaternion::from_rotation_matrix(&out.r_d).angle_to(&rb.q);
                if step >= 2000 {
                    worst_late = worst_late.max(err);
                }
            }
            let thrusts = motors.step(1e-3, cmd);
            let (_, moment) = motors.wrench(thrusts);
            for _ in 0..10 {
                rb.step(&moment, 1e-4);
            }
        }
        assert!(
            worst_late < 1f64.to_radians(),
            "{} deg between 2 and 3 s",
            worst_late.to_degrees()
        );
    }

    #[test]
    fn the_moment_is_the_rate_law_on_its_own_rate_command_plus_the_feed_forward() {
        // Eq 54 = -k_W (W - W_c) + W x J W - J (hat(W) R^T R_d W_d - R^T R_d W_d'), with
        // W_c = R^T R_d W_d - k_R / k_W e_R: the body-rate law the `ctbr` level drives.
        let quad = QuadParams::default();
        let mut ctl = GeometricController::new(&quad, GeometricGains::default()).unwrap();
        let q = UnitQuaternion::from_euler_angles(0.2, -0.1, 0.4);
        let w = Vector3::new(0.3, -0.5, 0.2);
        let tilt = Vector3::new(0.8, -0.4, 0.0);
        for k in 0..5 {
            let f = hover_force() + tilt * f64::from(k);
            let out = ctl
                .update(0.002, &q, &w, &f, &Vector3::zeros(), 0.1)
                .unwrap();
            let j = Matrix3::from_diagonal(&Vector3::from(quad.inertia));
            let rt_rd = q.to_rotation_matrix().into_inner().transpose() * out.r_d.matrix();
            let ff = -j * (w.cross(&(rt_rd * out.omega_d)) - rt_rd * out.omega_d_dot);
            let law = ctl.rate_moment(&w, &out.rates_cmd) + ff;
            assert!((law - out.moment).norm() < 1e-12, "{law} vs {}", out.moment);
        }
    }

    #[test]
    fn lee_lyapunov_function_never_increases() {
        // With isotropic gains, constant R_d and the gyroscopic term cancelled, J W' = -k_R e_R -
        // k_W W, and V = 1/2 W.J W + k_R Psi has V' = -k_W |W|^2 <= 0 (Lee 2010, Prop. 1:
        // Psi' = e_R . W). The controller runs every integration step to keep the check sharp.
        let quad = QuadParams::default();
        let gains = GeometricGains {
            k_r: [0.7; 3],
            k_omega: [0.1; 3],
            ..GeometricGains::default()
        };
        let (k_r, dt) = (0.7, 1e-4);
        let mut ctl = GeometricController::new(&quad, gains).unwrap();
        let q0 = UnitQuaternion::from_scaled_axis(Vector3::new(0.4, -1.0, 0.7).normalize() * 2.8);
        let mut rb = body(&quad, q0);
        let mut prev_v = f64::INFINITY;
        let mut psi0 = None;
        let mut psi = 0.0;
        for _ in 0..20000 {
            let out = ctl
                .update(dt, &rb.q, &rb.w, &hover_force(), &Vector3::zeros(), 0.3)
                .unwrap();
            psi = out.psi;
            let psi0 = *psi0.get_or_insert(psi);
            let v = 0.5 * rb.w.dot(&(rb.j * rb.w)) + k_r * psi;
            assert!(v <= prev_v + 1e-10, "V rose from {prev_v} to {v}");
            assert!(psi <= psi0 + 1e-12);
            prev_v = v;
            rb.step(&out.moment, dt);
        }
        assert!(psi < 1e-6, "Psi = {psi} after 2 s");
    }

    #[test]
    fn hover_thrust_carries_the_uav_and_half_the_payload_with_equal_rotors() {
        let quad = QuadParams::default();
        let mut ctl = GeometricController::new(&quad, GeometricGains::default()).unwrap();
        let out = ctl
            .update(
                0.002,
                &UnitQuaternion::identity(),
                &Vector3::zeros(),
                &hover_force(),
                &Vector3::zeros(),
                0.0,
            )
            .unwrap();
        let expect = (quad.mass + M_P / 2.0) * G;
        assert!((out.thrust - expect).abs() < 1e-12);
        assert!(out.moment.norm() < 1e-12);
        let w0 = out.rotor_speeds[0];
        assert!(out.rotor_speeds.iter().all(|w| (w - w0).abs() < 1e-9));
        // Each rotor carries a quarter: k w^2 = T / 4.
        assert!((quad.motor_constant * w0 * w0 - expect / 4.0).abs() < 1e-9);
        // And the rotors realise the thrust and moment through eq 56.
        let f =
            nalgebra::Vector4::from_fn(|i, _| quad.motor_constant * out.rotor_speeds[i].powi(2));
        let tm = allocation_matrix(&quad) * f;
        assert!((tm[0] - expect).abs() < 1e-9);
    }

    #[test]
    fn horizontal_force_tilts_the_thrust_axis_toward_it() {
        let quad = QuadParams::default();
        let mut ctl = GeometricController::new(&quad, GeometricGains::default()).unwrap();
        let fh = Vector3::new(1.5, -1.0, 0.0);
        let out = ctl
            .update(
                0.002,
                &UnitQuaternion::identity(),
                &Vector3::zeros(),
                &(hover_force() + fh),
                &Vector3::zeros(),
                0.0,
            )
            .unwrap();
        let b3 = out.r_d.matrix().column(2).into_owned();
        let vertical = (quad.mass + M_P / 2.0) * G;
        let expect = Vector3::new(fh.x, fh.y, vertical).normalize();
        assert!((b3 - expect).norm() < 1e-12, "{b3} vs {expect}");
        assert!(!out.tilt_limited);
        // Level UAV: only the vertical component of f is along R e3.
        assert!((out.thrust - vertical).abs() < 1e-12);
        // The moment turns body z toward the force: a +x component needs a positive pitch moment,
        // a -y component a positive roll moment.
        assert!(out.moment.y > 0.0 && out.moment.x > 0.0);

        // A force far beyond the cone is clipped to 35 deg, keeping its horizontal direction.
        let out = ctl
            .update(
                0.002,
                &UnitQuaternion::identity(),
                &Vector3::zeros(),
                &(hover_force() + fh * 20.0),
                &Vector3::zeros(),
                0.0,
            )
            .unwrap();
        let b3 = out.r_d.matrix().column(2).into_owned();
        assert!(out.tilt_limited);
        assert!((b3.z.acos() - 35f64.to_radians()).abs() < 1e-12);
        let h = Vector3::new(b3.x, b3.y, 0.0).normalize();
        assert!((h - Vector3::new(fh.x, fh.y, 0.0).normalize()).norm() < 1e-12);
    }

    #[test]
    fn desired_attitude_is_orthonormal_with_the_requested_yaw() {
        let quad = QuadParams::default();
        let mut ctl = GeometricController::new(&quad, GeometricGains::default()).unwrap();
        for (yaw, fx) in [(0.7, 0.0), (-2.5, 1.0), (3.0, -2.0)] {
            let out = ctl
                .update(
                    0.002,
                    &UnitQuaternion::identity(),
                    &Vector3::zeros(),
                    &(hover_force() + Vector3::new(fx, 0.5, 0.0)),
                    &Vector3::zeros(),
                    yaw,
                )
                .unwrap();
            let rd = out.r_d.matrix();
            assert!((rd.transpose() * rd - Matrix3::identity()).norm() < 1e-12);
            assert!((rd.determinant() - 1.0).abs() < 1e-12);
            // Lee's construction: b1_d is b1_c = [cos yaw, sin yaw, 0] projected onto the plane
            // normal to b3_d, normalised.
            let (b1, b3) = (rd.column(0).into_owned(), rd.column(2).into_owned());
            let b1c = Vector3::new(yaw.cos(), yaw.sin(), 0.0);
            let expect = (b1c - b3 * b1c.dot(&b3)).normalize();
            assert!((b1 - expect).norm() < 1e-12, "{b1} vs {expect}");
        }
    }

    #[test]
    fn rate_feedforward_removes_the_ramp_tracking_error() {
        // A yaw ramp psi_d = w t: with W_d estimated from R_d the steady error vanishes; without,
        // the PD loop settles where k_R e_R = k_W w, i.e. |e_R| = 0.07 / 0.15 at 1 rad/s.
        let rate = 1.0;
        let run = |ff: bool| {
            let quad = QuadParams::default();
            let gains = GeometricGains {
                rate_feedforward: ff,
                ..GeometricGains::default()
            };
            let mut ctl = GeometricController::new(&quad, gains).unwrap();
            let mut rb = body(&quad, UnitQuaternion::identity());
            let mut out = None;
            for i in 0..3000 {
                let t = i as f64 * 0.002;
                let o = ctl
                    .update(
                        0.002,
                        &rb.q,
                        &rb.w,
                        &hover_force(),
                        &Vector3::zeros(),
                        rate * t,
                    )
                    .unwrap();
                for _ in 0..20 {
                    rb.step(&o.moment, 1e-4);
                }
                out = Some(o);
            }
            out.unwrap()
        };
        let with = run(true);
        assert!((with.omega_d - Vector3::new(0.0, 0.0, rate)).norm() < 1e-6);
        assert!(with.e_r.norm() < 2e-3, "{}", with.e_r.norm());
        let without = run(false);
        let lag = without.e_r.z.abs();
        assert!((lag - 0.07 / 0.15).abs() < 1e-3, "lag {lag}");
    }

    #[test]
    fn rejects_invalid_parameters_and_inputs() {
        let quad = QuadParams::default();
        let bad = QuadParams {
            mass: -1.0,
            ..QuadParams::default()
        };
        assert!(matches!(
            GeometricController::new(&bad, GeometricGains::default()),
            Err(GeometricError::Params(_))
        ));
        let g = GeometricGains {
            k_r: [0.7, f64::NAN, 0.1],
            ..GeometricGains::default()
        };
        assert!(matches!(
            GeometricController::new(&quad, g),
            Err(GeometricError::Gain { field: "k_r.y", value }) if value.is_nan()
        ));
        let g = GeometricGains {
            tilt_max: 2.0,
            ..GeometricGains::default()
        };
        assert!(matches!(
            GeometricController::new(&quad, g),
            Err(GeometricError::Gain {
                field: "tilt_max",
                ..
            })
        ));
        let mut ctl = GeometricController::new(&quad, GeometricGains::default()).unwrap();
        let q = UnitQuaternion::identity();
        let z = Vector3::zeros();
        let nan = Vector3::new(0.0, f64::NAN, 0.0);
        assert_eq!(
            ctl.update(0.0, &q, &z, &z, &z, 0.0).unwrap_err(),
            GeometricError::TimeStep(0.0)
        );
        assert_eq!(
            ctl.update(0.002, &q, &nan, &z, &z, 0.0).unwrap_err(),
            GeometricError::NonFinite {
                field: "body_rates"
            }
        );
        assert_eq!(
            ctl.update(0.002, &q, &z, &nan, &z, 0.0).unwrap_err(),
            GeometricError::NonFinite {
                field: "force_on_payload"
            }
        );
        assert_eq!(
            ctl.update(0.002, &q, &z, &z, &nan, 0.0).unwrap_err(),
            GeometricError::NonFinite { field: "accel_ff" }
        );
        assert_eq!(
            ctl.update(0.002, &q, &z, &z, &z, f64::INFINITY)
                .unwrap_err(),
            GeometricError::NonFinite { field: "yaw_d" }
        );
        let qn = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(f64::NAN, 0.0, 0.0, 0.0));
        assert_eq!(
            ctl.update(0.002, &qn, &z, &z, &z, 0.0).unwrap_err(),
            GeometricError::NonFinite { field: "attitude" }
        );
        // Free fall requested (f = 0): no direction, b3_d is held, no NaN.
        let out = ctl
            .update(
                0.002,
                &q,
                &z,
                &Vector3::new(0.0, 0.0, -quad.mass * G),
                &z,
                0.0,
            )
            .unwrap();
        assert_eq!(out.thrust, 0.0);
        assert!(out.moment.iter().all(|v| v.is_finite()));
    }
}
