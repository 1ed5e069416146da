//! The leader's second UKF (sec. IV-C-2, eqs 33-39): the payload's leader end c1, its velocity and
//! acceleration, and the force the follower's cable exerts on the payload, from leader UKF 1's
//! estimate and the payload IMU at c1.
//!
//! State x = [p_c1, v_c1, a_c1, F_F] (12, eq 35), measurement y = [p_c1^m, a_c1^m] (eq 36).
//! Process (forward Euler): p_c1' = v_c1, v_c1' = a_c1, a_c1 a random walk (constant-acceleration
//! model), and F_F set from the payload's Newton equation (eqs 33-34)
//! F_F = m_p a_p - F_L + m_p g e3, a_p = a_c1 + w' x (R r) + w x (w x (R r)), r = r_{p/c1} =
//! [-L/2, 0, 0]. F_L enters as a known input (leader UKF 1's estimate); R, w come from the IMU's
//! orientation and gyro, w' from a filtered finite difference of the gyro.
//!
//! Choices where the paper is silent:
//! - p_c1^m (eq 37) uses leader UKF 1's position and force estimates, recomputed at every call, so
//!   the position update runs every call; it is skipped while |F_L| is below
//!   `min_leader_force` (slack cable: no direction).
//! - a_c1^m = R f + (0, 0, -g) from the IMU specific force f, used only when the accelerometer's
//!   sequence number changed; R is the latest orientation sample.
//! - w is the gyro rotated to the world frame and low-passed (time constant `rate_filter_tau`);
//!   w' is the finite difference of that filtered rate over the sample stamps, low-passed again
//!   (`rate_derivative_tau`): differentiating the raw gyro would amplify its noise by 1/dt.
//! - F_F's update is algebraic, so its additive process noise `follower_force_std` is a per-step
//!   standard deviation (model error of eqs 33-34: the noise of F_L and w'), not a rate.

use super::uav_force::{finite3, EstimatorError, UavForceEstimate};
use super::{block_diagonal, check_all_positive, check_vector_sample, seg, set_seg};
use crate::attitude::yaw_of_x_axis;
use crate::ukf::{Ukf, UkfParams};
use nalgebra::{Matrix3, SVector, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use tandemlift_env::measurements::PayloadImuMeasurements;
use tandemlift_env::params::PayloadParams;

/// Tuning and physical constants of [`PayloadUkf`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PayloadUkfConfig {
    /// Payload mass m_p \[kg\].
    pub payload_mass: f64,
    /// Bar length L \[m\].
    pub length: f64,
    /// Leader cable length l1 \[m\] (eq 37).
    pub leader_cable: f64,
    /// Gravity g [m/s^2] (acting along -z).
    pub gravity: f64,
    /// Position process noise [m/sqrt(s)].
    pub position_process: f64,
    /// Velocity process noise [m/s/sqrt(s)].
    pub velocity_process: f64,
    /// Acceleration random walk [m/s^2/sqrt(s)].
    pub accel_process: f64,
    /// Per-step standard deviation of the algebraic F_F model (eq 34) \[N\].
    pub follower_force_std: f64,
    /// Noise of p_c1^m (eq 37) \[m\]: the leader's position noise plus l1 times its force-direction
    /// error.
    pub p_c1_std: f64,
    /// Payload accelerometer noise [m/s^2].
    pub accel_std: f64,
    /// Low-pass time constant of the payload rate w \[s\].
    pub rate_filter_tau: f64,
    /// Low-pass time constant of the rate derivative w' \[s\].
    pub rate_derivative_tau: f64,
    /// Below this |F_L| \[N\] the cable direction is unusable and p_c1^m is skipped.
    pub min_leader_force: f64,
    /// Initial uncertainty of a_c1 [m/s^2].
    pub initial_accel_std: f64,
    /// Initial uncertainty of v_c1 [m/s].
    pub initial_velocity_std: f64,
    /// Unscented-transform parameters.
    pub ukf: UkfParams,
}

impl Default for PayloadUkfConfig {
    /// The paper's simulation payload, g = 9.81, noises matching the `paper` sensor preset.
    fn default() -> Self {
        Self::for_payload(&PayloadParams::default(), 9.81)
    }
}

impl PayloadUkfConfig {
    /// Config for the payload `payload` under gravity `gravity`, default tuning.
    pub fn for_payload(payload: &PayloadParams, gravity: f64) -> Self {
        Self {
            payload_mass: payload.mass,
            length: payload.length,
            leader_cable: payload.cable_leader,
            gravity,
            position_process: 0.01,
            velocity_process: 0.05,
            accel_process: 0.3,
            follower_force_std: 0.05,
            p_c1_std: 0.02,
            accel_std: 1.0,
            rate_filter_tau: 0.03,
            rate_derivative_tau: 0.1,
            min_leader_force: 0.5,
            initial_accel_std: 1.0,
            initial_velocity_std: 0.2,
            ukf: UkfParams::default(),
        }
    }

    /// Every field finite and positive, UKF parameters valid.
    pub fn validate(&self) -> Result<(), EstimatorError> {
        check_all_positive(&[
            ("payload_mass", self.payload_mass),
            ("length", self.length),
            ("leader_cable", self.leader_cable),
            ("gravity", self.gravity),
            ("position_process", self.position_process),
            ("velocity_process", self.velocity_process),
            ("accel_process", self.accel_process),
            ("follower_force_std", self.follower_force_std),
            ("p_c1_std", self.p_c1_std),
            ("accel_std", self.accel_std),
            ("rate_filter_tau", self.rate_filter_tau),
            ("rate_derivative_tau", self.rate_derivative_tau),
            ("min_leader_force", self.min_leader_force),
            ("initial_accel_std", self.initial_accel_std),
            ("initial_velocity_std", self.initial_velocity_std),
        ])?;
        self.ukf.validate(STATE)?;
        Ok(())
    }
}

/// Output of [`PayloadUkf`], world frame unless stated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadEstimate {
    /// p_c1 \[m\].
    pub p_c1: Vector3<f64>,
    /// v_c1 [m/s].
    pub v_c1: Vector3<f64>,
    /// a_c1 [m/s^2].
    pub a_c1: Vector3<f64>,
    /// F_F, the force the follower's cable exerts on the payload \[N\] (eq 34).
    pub follower_force: Vector3<f64>,
    /// theta, yaw of x^B \[rad\].
    pub theta: f64,
    /// Yaw rate w [rad/s] (world z of the filtered payload rate).
    pub omega: f64,
    /// Yaw acceleration w' [rad/s^2].
    pub omega_dot: f64,
    /// p_c2 = p_c1 + 2 R r_{p/c1} (eq 38) \[m\].
    pub p_c2: Vector3<f64>,
    /// v = x^B component of v_c1 (eq 39) [m/s].
    pub v: f64,
    /// Velocity of c2, v_c1 + w x (2 R r_{p/c1}) [m/s].
    pub v_c2: Vector3<f64>,
}

const STATE: usize = 12;
const P: usize = 0;
const V: usize = 3;
const A: usize = 6;
const FF: usize = 9;

type X = SVector<f64, STATE>;

/// Low-passed world-frame payload rate and its low-passed finite-difference derivative.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RateFilter {
    omega: Vector3<f64>,
    omega_dot: Vector3<f64>,
    stamp: f64,
    seq: u64,
}

/// The leader's UKF 2 (sec. IV-C-2). Initialises itself on the first call with a payload
/// orientation sample and a taut leader cable; until then [`PayloadUkf::step`] returns `None`.
#[derive(Debug, Clone, PartialEq)]
pub struct PayloadUkf {
    config: PayloadUkfConfig,
    ukf: Option<Ukf<STATE>>,
    rates: Option<RateFilter>,
    last_accel_seq: Option<u64>,
    orientation: Option<UnitQuaternion<f64>>,
}

impl PayloadUkf {
    /// A filter with a validated config.
    pub fn new(config: PayloadUkfConfig) -> Result<Self, EstimatorError> {
        config.validate()?;
        Ok(Self {
            config,
            ukf: None,
            rates: None,
            last_accel_seq: None,
            orientation: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PayloadUkfConfig {
        &self.config
    }

    /// Forgets the state; the next suitable step re-initialises.
    pub fn reset(&mut self) {
        self.ukf = None;
        self.rates = None;
        self.last_accel_seq = None;
        self.orientation = None;
    }

    /// Whether the filter has initialised.
    pub fn is_initialised(&self) -> bool {
        self.ukf.is_some()
    }

    /// Diagonal of the state covariance in the order [p_c1, v_c1, a_c1, F_F].
    pub fn covariance_diagonal(&self) -> Option<SVector<f64, STATE>> {
        self.ukf.as_ref().map(|u| u.covariance().diagonal())
    }

    /// r_{p/c1} = [-L/2, 0, 0] in the world frame.
    fn r_world(&self, q: &UnitQuaternion<f64>) -> Vector3<f64> {
        q * Vector3::new(-0.5 * self.config.length, 0.0, 0.0)
    }

    fn rates(&self) -> (Vector3<f64>, Vector3<f64>) {
        self.rates
            .map_or((Vector3::zeros(), Vector3::zeros()), |r| {
                (r.omega, r.omega_dot)
            })
    }

    /// Current estimate, `None` before initialisation.
    pub fn estimate(&self) -> Option<PayloadEstimate> {
        let (ukf, q) = (self.ukf.as_ref()?, self.orientation?);
        let x = ukf.state();
        let (w, wd) = self.rates();
        let r = self.r_world(&q);
        let p_c1 = seg(x, P);
        let v_c1 = seg(x, V);
        Some(PayloadEstimate {
            p_c1,
            v_c1,
            a_c1: seg(x, A),
            follower_force: seg(x, FF),
            theta: yaw_of_x_axis(&q),
            omega: w.z,
            omega_dot: wd.z,
            p_c2: p_c1 + r * 2.0,
            v: (q.inverse() * v_c1).x,
            v_c2: v_c1 + w.cross(&(r * 2.0)),
        })
    }

    /// p_c1^m = p_L - l1 F_L / |F_L| (eq 37), `None` for a slack cable.
    fn p_c1_measurement(&self, leader: &UavForceEstimate) -> Option<Vector3<f64>> {
        let n = leader.force.norm();
        (n >= self.config.min_leader_force)
            .then(|| leader.position - leader.force * (self.config.leader_cable / n))
    }

    /// F_F from eqs 33-34 for a given a_c1.
    fn follower_force_of(
        &self,
        a_c1: &Vector3<f64>,
        f_l: &Vector3<f64>,
        r: &Vector3<f64>,
        w: &Vector3<f64>,
        wd: &Vector3<f64>,
    ) -> Vector3<f64> {
        let c = &self.config;
        let a_p = a_c1 + wd.cross(r) + w.cross(&w.cross(r));
        a_p * c.payload_mass - f_l + Vector3::new(0.0, 0.0, c.payload_mass * c.gravity)
    }

    fn update_rates(&mut self, dt: f64, imu: &PayloadImuMeasurements) {
        let (Some(g), Some(q)) = (imu.gyro, self.orientation) else {
            return;
        };
        let w_world = q * g.value;
        let c = &self.config;
        self.rates = Some(match self.rates {
            None => RateFilter {
                omega: w_world,
                omega_dot: Vector3::zeros(),
                stamp: g.stamp,
                seq: g.seq,
            },
            Some(r) if r.seq == g.seq => r,
            Some(r) => {
                // Stamps drive the filter so it does not depend on the call rate; a stamp that
                // does not advance falls back to the call period.
                let h = if g.stamp > r.stamp {
                    g.stamp - r.stamp
                } else {
                    dt
                };
                let omega = r.omega + (w_world - r.omega) * (h / (c.rate_filter_tau + h));
                let raw = (omega - r.omega) / h;
                let omega_dot =
                    r.omega_dot + (raw - r.omega_dot) * (h / (c.rate_derivative_tau + h));
                RateFilter {
                    omega,
                    omega_dot,
                    stamp: g.stamp,
                    seq: g.seq,
                }
            }
        });
    }

    /// One filter cycle: refresh the IMU rates, predict over `dt` with leader UKF 1's current
    /// estimate as input, then update with p_c1^m (eq 37) and a fresh a_c1^m.
    pub fn step(
        &mut self,
        dt: f64,
        leader: &UavForceEstimate,
        imu: &PayloadImuMeasurements,
    ) -> Result<Option<PayloadEstimate>, EstimatorError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(EstimatorError::InvalidInput("dt"));
        }
        if !(finite3(&leader.position) && finite3(&leader.force) && finite3(&leader.velocity)) {
            return Err(EstimatorError::InvalidInput("leader estimate"));
        }
        check_imu(imu)?;
        if let Some(o) = imu.orientation {
            self.orientation = Some(o.value);
        }
        self.update_rates(dt, imu);
        let Some(q_imu) = self.orientation else {
            return Ok(None);
        };
        let c = self.config.clone();
        let r = self.r_world(&q_imu);
        let (w, wd) = self.rates();
        let f_l = leader.force;
        let p_meas = self.p_c1_measurement(leader);
        let a_meas = match imu.accel {
            Some(s) if self.last_accel_seq != Some(s.seq) => {
                self.last_accel_seq = Some(s.seq);
                Some(q_imu * s.value - Vector3::new(0.0, 0.0, c.gravity))
            }
            _ => None,
        };

        let Some(mut ukf) = self.ukf.take() else {
            let Some(p_c1) = p_meas else {
                return Ok(None);
            };
            let mut x = X::zeros();
            set_seg(&mut x, P, &p_c1);
            set_seg(&mut x, V, &leader.velocity);
            let a0 = a_meas.unwrap_or_else(Vector3::zeros);
            set_seg(&mut x, A, &a0);
            set_seg(&mut x, FF, &self.follower_force_of(&a0, &f_l, &r, &w, &wd));
            let m = c.payload_mass;
            let p0 = block_diagonal(&[
                (P, c.p_c1_std.powi(2)),
                (V, c.initial_velocity_std.powi(2)),
                (A, c.initial_accel_std.powi(2)),
                (
                    FF,
                    (m * c.initial_accel_std).powi(2) + c.follower_force_std.powi(2),
                ),
            ]);
            self.ukf = Some(Ukf::new(x, p0, c.ukf)?);
            return Ok(self.estimate());
        };

        let qm = block_diagonal(&[
            (P, c.position_process.powi(2) * dt),
            (V, c.velocity_process.powi(2) * dt),
            (A, c.accel_process.powi(2) * dt),
            (FF, c.follower_force_std.powi(2)),
        ]);
        let this = &*self;
        ukf.predict(
            |x| {
                let a = seg(x, A);
                let mut xn = *x;
                set_seg(&mut xn, P, &(seg(x, P) + seg(x, V) * dt));
                set_seg(&mut xn, V, &(seg(x, V) + a * dt));
                set_seg(&mut xn, FF, &this.follower_force_of(&a, &f_l, &r, &w, &wd));
                xn
            },
            &qm,
        )?;
        if let Some(z) = p_meas {
            let rm = Matrix3::identity() * c.p_c1_std.powi(2);
            ukf.update_rows(&z, P, &rm)?;
        }
        if let Some(z) = a_meas {
            let rm = Matrix3::identity() * c.accel_std.powi(2);
            ukf.update_rows(&z, A, &rm)?;
        }
        self.ukf = Some(ukf);
        Ok(self.estimate())
    }
}

fn check_imu(imu: &PayloadImuMeasurements) -> Result<(), EstimatorError> {
    if let Some(s) = &imu.orientation {
        if !s.value.coords.iter().all(|c| c.is_finite()) {
            return Err(EstimatorError::InvalidInput("payload orientation sample"));
        }
    }
    if imu.gyro.is_some_and(|s| !s.stamp.is_finite()) {
        return Err(EstimatorError::InvalidInput("payload gyro sample"));
    }
    check_vector_sample(&imu.gyro, "payload gyro sample")?;
    check_vector_sample(&imu.accel, "payload accel sample")
}

#[cfg(test)]
mod tests {
    use super::*;
    use tandemlift_env::measurements::Sample;
    use tandemlift_env::rng::Rng;

    fn sample<T>(value: T, stamp: f64, seq: u64) -> Option<Sample<T>> {
        Some(Sample { value, stamp, seq })
    }

    /// A level rigid bar whose centre moves at constant velocity while it yaws at a constant rate:
    /// a_p = 0, so F_L + F_F = m_p g e3; the leader pulls along x^B, the follower holds back.
    #[test]
    fn recovers_follower_force_and_c2_on_a_spinning_bar() {
        let cfg = PayloadUkfConfig::default();
        let (m, l, l1, g) = (cfg.payload_mass, cfg.length, cfg.leader_cable, cfg.gravity);
        let v_p = Vector3::new(0.3, 0.1, 0.0);
        let (theta0, omega) = (0.4, 1.0);
        let f0 = 0.8;
        let mut ukf = PayloadUkf::new(cfg.clone()).unwrap();
        let mut rng = Rng::new(9, 4);
        let dt = 0.01;
        let (mut ff_sq, mut ff_mean, mut pc2_sq, mut v_sq, mut n) =
            (0.0, Vector3::zeros(), 0.0, 0.0, 0.0);
        for k in 0..1000u64 {
            let t = k as f64 * dt;
            let q = UnitQuaternion::from_euler_angles(0.0, 0.0, theta0 + omega * t);
            let xb = q * Vector3::x();
            let p_p = Vector3::new(1.0, -2.0, 1.5) + v_p * t;
            let c1 = p_p + xb * (0.5 * l);
            let c2 = p_p - xb * (0.5 * l);
            let v_c1 = v_p + Vector3::z().cross(&xb) * (omega * 0.5 * l);
            let a_c1 = -xb * (omega * omega * 0.5 * l);
            let f_l = Vector3::new(0.0, 0.0, 0.5 * m * g) + xb * f0;
            let f_f = Vector3::new(0.0, 0.0, 0.5 * m * g) - xb * f0;
            let leader = UavForceEstimate {
                position: c1 + f_l.normalize() * l1 + rng.normal3(0.002),
                velocity: v_c1,
                force: f_l + rng.normal3(0.05),
                attitude: UnitQuaternion::identity(),
                body_rates: Vector3::zeros(),
            };
            let imu = PayloadImuMeasurements {
                orientation: sample(
                    q * UnitQuaternion::from_scaled_axis(rng.normal3(0.002)),
                    t,
                    k,
                ),
                gyro: sample(Vector3::new(0.0, 0.0, omega) + rng.normal3(0.09), t, k),
                accel: sample(
                    q.inverse() * (a_c1 + Vector3::new(0.0, 0.0, g)) + rng.normal3(1.0),
                    t,
                    k,
                ),
            };
            let est = ukf.step(dt, &leader, &imu).unwrap().unwrap();
            if t > 4.0 {
                let e = est.follower_force - f_f;
                ff_sq += e.norm_squared();
                ff_mean += e;
                pc2_sq += (est.p_c2 - c2).norm_squared();
                v_sq += (est.v - v_p.dot(&xb)).powi(2);
                n += 1.0;
                assert!((est.theta - (theta0 + omega * t)).sin().abs() < 0.02);
                assert!((est.omega - omega).abs() < 0.15);
            }
        }
        let ff_rms = (ff_sq / n).sqrt();
        let ff_bias = (ff_mean / n).norm();
        let pc2_rms = (pc2_sq / n).sqrt();
        let v_rms = (v_sq / n).sqrt();
        // |F_F| is about 2.6 N; the centripetal term that must cancel is m w^2 L / 2 = 0.25 N.
        assert!(ff_rms < 0.2, "F_F RMS error {ff_rms}");
        assert!(ff_bias < 0.05, "F_F bias {ff_bias}");
        assert!(pc2_rms < 0.02, "p_c2 RMS error {pc2_rms}");
        assert!(v_rms < 0.05, "v RMS error {v_rms}");
    }

    /// The rate filter must recover a constant yaw acceleration (w' term of eq 33).
    #[test]
    fn yaw_acceleration_from_gyro() {
        let mut ukf = PayloadUkf::new(PayloadUkfConfig::default()).unwrap();
        let alpha = 0.5;
        let dt = 0.01;
        let mut last = None;
        for k in 0..300u64 {
            let t = k as f64 * dt;
            let yaw = 0.5 * alpha * t * t;
            let leader = UavForceEstimate {
                position: Vector3::new(0.0, 0.0, 2.0),
                velocity: Vector3::zeros(),
                force: Vector3::new(0.0, 0.0, 2.45),
                attitude: UnitQuaternion::identity(),
                body_rates: Vector3::zeros(),
            };
            let imu = PayloadImuMeasurements {
                orientation: sample(UnitQuaternion::from_euler_angles(0.0, 0.0, yaw), t, k),
                gyro: sample(Vector3::new(0.0, 0.0, alpha * t), t, k),
                accel: None,
            };
            last = ukf.step(dt, &leader, &imu).unwrap();
        }
        let est = last.unwrap();
        assert!((est.omega_dot - alpha).abs() < 1e-6, "{}", est.omega_dot);
        // The low-pass lags a ramp by its time constant.
        let lag = ukf.config().rate_filter_tau;
        assert!(
            (est.omega - alpha * (2.99 - lag)).abs() < 0.01,
            "{}",
            est.omega
        );
    }

    #[test]
    fn waits_for_orientation_and_taut_cable_and_rejects_bad_input() {
        let cfg = PayloadUkfConfig {
            accel_std: 0.0,
            ..Default::default()
        };
        assert!(matches!(
            PayloadUkf::new(cfg),
            Err(EstimatorError::InvalidConfig {
                field: "accel_std",
                ..
            })
        ));
        let mut ukf = PayloadUkf::new(PayloadUkfConfig::default()).unwrap();
        let mut leader = UavForceEstimate {
            position: Vector3::new(0.0, 0.0, 2.0),
            velocity: Vector3::zeros(),
            force: Vector3::new(0.0, 0.0, 0.1),
            attitude: UnitQuaternion::identity(),
            body_rates: Vector3::zeros(),
        };
        let no_imu = PayloadImuMeasurements::default();
        assert!(ukf.step(0.01, &leader, &no_imu).unwrap().is_none());
        let imu = PayloadImuMeasurements {
            orientation: sample(UnitQuaternion::identity(), 0.0, 0),
            ..Default::default()
        };
        // Slack cable: no p_c1^m, no initialisation.
        assert!(ukf.step(0.01, &leader, &imu).unwrap().is_none());
        leader.force = Vector3::new(0.0, 0.0, 2.45);
        let est = ukf.step(0.01, &leader, &imu).unwrap().unwrap();
        // Eq 37: c1 hangs l1 below the leader; eq 38: c2 is L behind c1 along -x^B.
        let l1 = ukf.config().leader_cable;
        assert!((est.p_c1 - Vector3::new(0.0, 0.0, 2.0 - l1)).norm() < 1e-12);
        assert!((est.p_c2 - Vector3::new(-1.0, 0.0, 2.0 - l1)).norm() < 1e-12);
        // Hanging at rest: F_F = m_p g e3 - F_L.
        assert!((est.follower_force - Vector3::new(0.0, 0.0, 0.5 * 9.81 - 2.45)).norm() < 1e-12);
        assert!(ukf.step(-0.01, &leader, &imu).is_err());
        leader.force.x = f64::INFINITY;
        assert!(matches!(
            ukf.step(0.01, &leader, &imu),
            Err(EstimatorError::InvalidInput("leader estimate"))
        ));
    }
}
