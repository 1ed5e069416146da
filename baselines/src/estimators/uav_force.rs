//! The UAV's own UKF: the follower UKF (sec. IV-B, eqs 29-32) and the leader's first UKF
//! (sec. IV-C-1, the same filter with the subscript F replaced by L).
//!
//! State x = [p, v, F, eps, w] (15, eq 31), measurement y = [p^m, v^m, eps^m, w^m] (12, eq 32).
//! Process (forward Euler, eqs 27-30): p' = v, m v' = R T e3 - m g e3 - F, F a random walk (eq 28),
//! attitude q' = q * (0, w / 2) and w a random walk, or w' = J^-1 (M - w x J w) when the commanded
//! moment is passed. F is the force the UAV's cable exerts on the payload, world frame; the UAV
//! feels -F. eps is the USQUE error of the attitude relative to a reference quaternion kept outside
//! the state ([`crate::attitude::UsqueAttitude`]).
//!
//! Measurement updates run per sensor and only for samples whose sequence number changed, one
//! sequential UKF update per fresh sensor. The measurement model is a selection of state rows and
//! the sensors' noises are independent, so sequential updates give the same posterior as one
//! joint update over the fresh subset, and stale sensors are simply skipped. Being linear, each
//! update uses [`Ukf::update_rows`] (the linear update, which equals the unscented update
//! exactly). The accelerometer is not used: the paper's measurement vector (eq 32) has none.
//!
//! Sample stamps are not used for timing: a sample is taken as valid at the time of the call that
//! first sees it, which is off by at most one sensor period.

use super::{block_diagonal, check_all_positive, check_vector_sample, seg, set_seg};
use crate::attitude::{integrate_body_rate, Grp, UsqueAttitude};
use crate::ukf::{Ukf, UkfError, UkfParams};
use nalgebra::{Matrix3, SVector, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use tandemlift_env::measurements::{Sample, UavMeasurements};
use tandemlift_env::params::QuadParams;

/// Why an estimator rejected its input or failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimatorError {
    /// A configuration field is NaN, infinite or not positive.
    #[error("invalid estimator config `{field}` = {value}: must be finite and positive")]
    InvalidConfig { field: &'static str, value: f64 },
    /// A per-step input is NaN/infinite or out of range (e.g. dt <= 0).
    #[error("invalid estimator input `{0}`")]
    InvalidInput(&'static str),
    /// The filter failed numerically (covariance lost definiteness, NaN); call `reset`.
    #[error("UKF failure: {0}")]
    Ukf(#[from] UkfError),
}

pub(crate) fn check_positive(field: &'static str, value: f64) -> Result<(), EstimatorError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(EstimatorError::InvalidConfig { field, value })
    }
}

pub(crate) fn finite3(v: &Vector3<f64>) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// Tuning and physical constants of [`UavForceUkf`].
///
/// Process noises are random-walk intensities (standard deviation growth per sqrt(s)); the
/// per-step covariance is intensity^2 dt. Measurement noises are per-sample standard deviations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UavForceConfig {
    /// UAV mass m \[kg\].
    pub mass: f64,
    /// Gravity g [m/s^2] (acting along -z).
    pub gravity: f64,
    /// Principal inertia of the UAV [kg m^2], used only when a commanded moment is given.
    pub inertia: [f64; 3],
    /// Position process noise [m/sqrt(s)].
    pub position_process: f64,
    /// Velocity process noise [m/s/sqrt(s)]: unmodelled accelerations not explained by F.
    pub velocity_process: f64,
    /// Force random walk (eq 28 plus noise) [N/sqrt(s)]: how fast F may change.
    pub force_process: f64,
    /// Attitude process noise [rad/sqrt(s)].
    pub attitude_process: f64,
    /// Body-rate random walk [rad/s/sqrt(s)].
    pub rate_process: f64,
    /// Position sensor noise \[m\].
    pub position_std: f64,
    /// Velocity sensor noise [m/s].
    pub velocity_std: f64,
    /// Attitude sensor noise \[rad\] per axis.
    pub attitude_std: f64,
    /// Gyro noise [rad/s].
    pub gyro_std: f64,
    /// Initial force uncertainty \[N\]. The other initial uncertainties are 10x the sensor noise.
    pub initial_force_std: f64,
    /// Unscented-transform parameters.
    pub ukf: UkfParams,
}

impl Default for UavForceConfig {
    /// RotorS hummingbird, g = 9.81, noises matching the `paper` sensor preset.
    fn default() -> Self {
        Self::for_quad(&QuadParams::default(), 9.81)
    }
}

impl UavForceConfig {
    /// Config for a UAV with parameters `quad` under gravity `gravity`, default tuning.
    pub fn for_quad(quad: &QuadParams, gravity: f64) -> Self {
        Self {
            mass: quad.mass,
            gravity,
            inertia: quad.inertia,
            position_process: 0.01,
            velocity_process: 0.1,
            force_process: 0.3,
            attitude_process: 0.01,
            rate_process: 5.0,
            position_std: 0.002,
            velocity_std: 0.01,
            attitude_std: 0.005,
            gyro_std: 0.09,
            initial_force_std: 3.0,
            ukf: UkfParams::default(),
        }
    }

    /// Every field finite and positive, UKF parameters valid.
    pub fn validate(&self) -> Result<(), EstimatorError> {
        check_all_positive(&[
            ("mass", self.mass),
            ("gravity", self.gravity),
            ("inertia[0]", self.inertia[0]),
            ("inertia[1]", self.inertia[1]),
            ("inertia[2]", self.inertia[2]),
            ("position_process", self.position_process),
            ("velocity_process", self.velocity_process),
            ("force_process", self.force_process),
            ("attitude_process", self.attitude_process),
            ("rate_process", self.rate_process),
            ("position_std", self.position_std),
            ("velocity_std", self.velocity_std),
            ("attitude_std", self.attitude_std),
            ("gyro_std", self.gyro_std),
            ("initial_force_std", self.initial_force_std),
        ])?;
        self.ukf.validate(STATE)?;
        Ok(())
    }
}

/// What the UAV knows about its own command during one filter step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavCommand {
    /// Commanded collective thrust T \[N\] along body z.
    pub thrust: f64,
    /// Commanded body moment [N m]; `None` makes the body rate a random walk.
    pub moment: Option<Vector3<f64>>,
}

impl UavCommand {
    /// Thrust only (body rate as a random walk).
    pub fn thrust(thrust: f64) -> Self {
        Self {
            thrust,
            moment: None,
        }
    }
}

/// Output of [`UavForceUkf`]; world frame except the body rates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavForceEstimate {
    /// p \[m\].
    pub position: Vector3<f64>,
    /// v [m/s].
    pub velocity: Vector3<f64>,
    /// F, the force the UAV's cable exerts on the payload \[N\] (the UAV feels -F).
    pub force: Vector3<f64>,
    /// Body-to-world attitude.
    pub attitude: UnitQuaternion<f64>,
    /// w, body frame [rad/s].
    pub body_rates: Vector3<f64>,
}

const STATE: usize = 15;
const P: usize = 0;
const V: usize = 3;
const F: usize = 6;
const EPS: usize = 9;
const W: usize = 12;

type X = SVector<f64, STATE>;

#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct LastSeq {
    position: Option<u64>,
    velocity: Option<u64>,
    attitude: Option<u64>,
    gyro: Option<u64>,
}

fn fresh<T: Copy>(sample: &Option<Sample<T>>, last: &mut Option<u64>) -> Option<T> {
    match sample {
        Some(s) if *last != Some(s.seq) => {
            *last = Some(s.seq);
            Some(s.value)
        }
        _ => None,
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Running {
    ukf: Ukf<STATE>,
    att: UsqueAttitude<STATE>,
}

/// The follower UKF / leader UKF 1 (sec. IV-B, IV-C-1). Initialises itself from the first call
/// that has position and attitude samples; until then [`UavForceUkf::step`] returns `None`.
#[derive(Debug, Clone, PartialEq)]
pub struct UavForceUkf {
    config: UavForceConfig,
    running: Option<Running>,
    last: LastSeq,
}

impl UavForceUkf {
    /// A filter with a validated config.
    pub fn new(config: UavForceConfig) -> Result<Self, EstimatorError> {
        config.validate()?;
        Ok(Self {
            config,
            running: None,
            last: LastSeq::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &UavForceConfig {
        &self.config
    }

    /// Forgets the state; the next step with position and attitude re-initialises.
    pub fn reset(&mut self) {
        self.running = None;
        self.last = LastSeq::default();
    }

    /// Whether the filter has initialised.
    pub fn is_initialised(&self) -> bool {
        self.running.is_some()
    }

    /// Current estimate, `None` before initialisation.
    pub fn estimate(&self) -> Option<UavForceEstimate> {
        self.running.as_ref().map(|r| {
            let x = r.ukf.state();
            UavForceEstimate {
                position: seg(x, P),
                velocity: seg(x, V),
                force: seg(x, F),
                attitude: r.att.attitude_of(x),
                body_rates: seg(x, W),
            }
        })
    }

    /// Diagonal of the state covariance in the order [p, v, F, eps, w].
    pub fn covariance_diagonal(&self) -> Option<SVector<f64, STATE>> {
        self.running.as_ref().map(|r| r.ukf.covariance().diagonal())
    }

    /// One filter cycle: predict over `dt` with the command, then update with every sensor whose
    /// sample is new. The first call that has position and attitude initialises the filter
    /// instead (F starts at the hover balance R T e3 - m g e3, i.e. v' = 0 in eq 30).
    pub fn step(
        &mut self,
        dt: f64,
        cmd: &UavCommand,
        meas: &UavMeasurements,
    ) -> Result<Option<UavForceEstimate>, EstimatorError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(EstimatorError::InvalidInput("dt"));
        }
        if !cmd.thrust.is_finite() {
            return Err(EstimatorError::InvalidInput("thrust"));
        }
        if let Some(m) = &cmd.moment {
            if !finite3(m) {
                return Err(EstimatorError::InvalidInput("moment"));
            }
        }
        check_measurements(meas)?;
        if self.running.is_none() {
            self.try_initialise(cmd, meas)?;
            return Ok(self.estimate());
        }
        self.predict(dt, cmd)?;
        self.update(meas)?;
        Ok(self.estimate())
    }

    fn try_initialise(
        &mut self,
        cmd: &UavCommand,
        meas: &UavMeasurements,
    ) -> Result<(), EstimatorError> {
        let (Some(pos), Some(att)) = (meas.position, meas.attitude) else {
            return Ok(());
        };
        let c = &self.config;
        let mut x = X::zeros();
        set_seg(&mut x, P, &pos.value);
        let (v_var, w_var) = (
            meas.velocity
                .map_or(1.0, |_| (10.0 * c.velocity_std).powi(2)),
            meas.gyro.map_or(1.0, |_| (10.0 * c.gyro_std).powi(2)),
        );
        if let Some(v) = meas.velocity {
            set_seg(&mut x, V, &v.value);
        }
        let force = att.value * Vector3::new(0.0, 0.0, cmd.thrust)
            - Vector3::new(0.0, 0.0, c.mass * c.gravity);
        set_seg(&mut x, F, &force);
        if let Some(g) = meas.gyro {
            set_seg(&mut x, W, &g.value);
        }
        let p0 = block_diagonal(&[
            (P, (10.0 * c.position_std).powi(2)),
            (V, v_var),
            (F, c.initial_force_std.powi(2)),
            (EPS, (10.0 * c.attitude_std).powi(2)),
            (W, w_var),
        ]);
        let ukf = Ukf::new(x, p0, c.ukf)?;
        let att = UsqueAttitude::new(att.value, EPS, Grp::default())?;
        self.last = LastSeq {
            position: meas.position.map(|s| s.seq),
            velocity: meas.velocity.map(|s| s.seq),
            attitude: meas.attitude.map(|s| s.seq),
            gyro: meas.gyro.map(|s| s.seq),
        };
        self.running = Some(Running { ukf, att });
        Ok(())
    }

    fn predict(&mut self, dt: f64, cmd: &UavCommand) -> Result<(), EstimatorError> {
        let c = &self.config;
        let Some(run) = self.running.as_mut() else {
            return Ok(());
        };
        let q = block_diagonal(&[
            (P, c.position_process.powi(2) * dt),
            (V, c.velocity_process.powi(2) * dt),
            (F, c.force_process.powi(2) * dt),
            (EPS, c.attitude_process.powi(2) * dt),
            (W, c.rate_process.powi(2) * dt),
        ]);
        let (m, g, thrust) = (c.mass, c.gravity, cmd.thrust);
        let j = Matrix3::from_diagonal(&Vector3::from(c.inertia));
        let j_inv = Matrix3::from_diagonal(&Vector3::from(c.inertia).map(|v| 1.0 / v));
        let moment = cmd.moment;
        let att = &mut run.att;
        run.ukf.predict_sigma(
            |pts| {
                att.propagate(pts, |x, q| {
                    let p = seg(x, P);
                    let v = seg(x, V);
                    let f = seg(x, F);
                    let w = seg(x, W);
                    // Eq 30: m v' = R T e3 - m g e3 - F.
                    let acc =
                        (q * Vector3::new(0.0, 0.0, thrust) - f) / m - Vector3::new(0.0, 0.0, g);
                    let mut xn = *x;
                    set_seg(&mut xn, P, &(p + v * dt));
                    set_seg(&mut xn, V, &(v + acc * dt));
                    if let Some(mo) = moment {
                        let wd = j_inv * (mo - w.cross(&(j * w)));
                        set_seg(&mut xn, W, &(w + wd * dt));
                    }
                    (xn, integrate_body_rate(q, &w, dt))
                })
            },
            &q,
        )?;
        run.att.fold(run.ukf.state_mut());
        Ok(())
    }

    fn update(&mut self, meas: &UavMeasurements) -> Result<(), EstimatorError> {
        let c = &self.config;
        let Some(run) = self.running.as_mut() else {
            return Ok(());
        };
        let r_of = |std: f64| Matrix3::identity() * (std * std);
        if let Some(p) = fresh(&meas.position, &mut self.last.position) {
            run.ukf.update_rows(&p, P, &r_of(c.position_std))?;
        }
        if let Some(v) = fresh(&meas.velocity, &mut self.last.velocity) {
            run.ukf.update_rows(&v, V, &r_of(c.velocity_std))?;
        }
        if let Some(qm) = fresh(&meas.attitude, &mut self.last.attitude) {
            // eps^m relative to the current reference; the state's eps is zero after each fold
            // and only moves through the earlier updates of this cycle.
            let z = run.att.measured_error(&qm);
            run.ukf.update_rows(&z, EPS, &r_of(c.attitude_std))?;
        }
        if let Some(w) = fresh(&meas.gyro, &mut self.last.gyro) {
            run.ukf.update_rows(&w, W, &r_of(c.gyro_std))?;
        }
        run.att.fold(run.ukf.state_mut());
        Ok(())
    }
}

fn check_measurements(m: &UavMeasurements) -> Result<(), EstimatorError> {
    check_vector_sample(&m.position, "position sample")?;
    check_vector_sample(&m.velocity, "velocity sample")?;
    if let Some(s) = &m.attitude {
        if !s.value.coords.iter().all(|c| c.is_finite()) {
            return Err(EstimatorError::InvalidInput("attitude sample"));
        }
    }
    check_vector_sample(&m.gyro, "gyro sample")
}

#[cfg(test)]
mod tests {
    use super::*;
    use tandemlift_env::rng::Rng;

    fn sample<T>(value: T, stamp: f64, seq: u64) -> Option<Sample<T>> {
        Some(Sample { value, stamp, seq })
    }

    /// A UAV with a fixed tilt yawing at a constant rate, thrust constant, pulled by a constant
    /// cable force. Truth is integrated at 1 kHz; the filter runs at 100 Hz on noisy samples.
    fn run_constant_force(use_moment: bool) -> (f64, f64, f64) {
        let cfg = UavForceConfig::default();
        let (m, g) = (cfg.mass, cfg.gravity);
        let f_true = Vector3::new(0.6, -0.4, 2.6);
        let thrust = m * g + 2.5;
        let yaw_rate = 0.3;
        let tilt = UnitQuaternion::from_euler_angles(0.08, -0.05, 0.0);
        let q_of = |t: f64| UnitQuaternion::from_euler_angles(0.0, 0.0, yaw_rate * t) * tilt;
        // Body rate of q(t) = Rz(yaw_rate t) * tilt: R^T (0, 0, yaw_rate).
        let w_body = tilt.inverse() * Vector3::new(0.0, 0.0, yaw_rate);
        let j = Matrix3::from_diagonal(&Vector3::from(cfg.inertia));
        let moment = w_body.cross(&(j * w_body));
        let mut ukf = UavForceUkf::new(cfg.clone()).unwrap();
        let mut rng = Rng::new(42, 3);
        let (mut p, mut v) = (Vector3::new(1.0, 2.0, 3.0), Vector3::zeros());
        let mut t = 0.0;
        let mut errs = Vec::new();
        let mut att_err: f64 = 0.0;
        for k in 0..800u64 {
            for _ in 0..10 {
                let acc = (q_of(t) * Vector3::new(0.0, 0.0, thrust) - f_true) / m
                    - Vector3::new(0.0, 0.0, g);
                p += v * 1e-3 + acc * 0.5e-6;
                v += acc * 1e-3;
                t += 1e-3;
            }
            let meas = UavMeasurements {
                position: sample(p + rng.normal3(cfg.position_std), t, k),
                velocity: sample(v + rng.normal3(cfg.velocity_std), t, k),
                attitude: sample(
                    q_of(t) * UnitQuaternion::from_scaled_axis(rng.normal3(cfg.attitude_std)),
                    t,
                    k,
                ),
                gyro: sample(w_body + rng.normal3(cfg.gyro_std), t, k),
                accel: None,
            };
            let cmd = UavCommand {
                thrust,
                moment: use_moment.then_some(moment),
            };
            let est = ukf.step(0.01, &cmd, &meas).unwrap().unwrap();
            if t > 3.0 {
                errs.push((est.force - f_true).norm());
                att_err = att_err.max(est.attitude.angle_to(&q_of(t)));
                assert!((est.position - p).norm() < 0.01);
                assert!((est.velocity - v).norm() < 0.05);
            }
        }
        let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
        let worst = errs.iter().cloned().fold(0.0, f64::max);
        (rms / f_true.norm(), worst / f_true.norm(), att_err)
    }

    #[test]
    fn force_estimate_converges_to_constant_force() {
        for use_moment in [false, true] {
            let (rel_rms, rel_worst, att_err) = run_constant_force(use_moment);
            assert!(rel_rms < 0.03, "relative RMS force error {rel_rms}");
            assert!(att_err < 0.01, "attitude error {att_err}");
            assert!(rel_worst < 0.08, "relative worst force error {rel_worst}");
        }
    }

    #[test]
    fn waits_for_position_and_attitude_then_skips_stale_samples() {
        let mut ukf = UavForceUkf::new(UavForceConfig::default()).unwrap();
        let cmd = UavCommand::thrust(7.0);
        let only_pos = UavMeasurements {
            position: sample(Vector3::new(0.0, 0.0, 1.0), 0.0, 0),
            ..Default::default()
        };
        assert!(ukf.step(0.01, &cmd, &only_pos).unwrap().is_none());
        let both = UavMeasurements {
            attitude: sample(UnitQuaternion::identity(), 0.0, 0),
            ..only_pos
        };
        let e0 = ukf.step(0.01, &cmd, &both).unwrap().unwrap();
        assert!((e0.position - Vector3::new(0.0, 0.0, 1.0)).norm() < 1e-12);
        // Hover balance: F = T e3 - m g e3.
        let m = ukf.config().mass;
        assert!((e0.force.z - (7.0 - m * 9.81)).abs() < 1e-12);
        // The same samples again are stale: the step is a pure prediction, so the position
        // variance grows instead of shrinking.
        let var0 = ukf.covariance_diagonal().unwrap()[0];
        ukf.step(0.01, &cmd, &both).unwrap();
        let var1 = ukf.covariance_diagonal().unwrap()[0];
        assert!(var1 > var0, "{var1} <= {var0}");
        // A fresh position sample shrinks it.
        let fresh_pos = UavMeasurements {
            position: sample(Vector3::new(0.0, 0.0, 1.0), 0.02, 1),
            ..both
        };
        ukf.step(0.01, &cmd, &fresh_pos).unwrap();
        assert!(ukf.covariance_diagonal().unwrap()[0] < var1);
    }

    #[test]
    fn rejects_bad_config_and_inputs() {
        let cfg = UavForceConfig {
            mass: -1.0,
            ..Default::default()
        };
        assert!(matches!(
            UavForceUkf::new(cfg),
            Err(EstimatorError::InvalidConfig { field: "mass", .. })
        ));
        let cfg = UavForceConfig {
            gyro_std: f64::NAN,
            ..Default::default()
        };
        assert!(matches!(
            UavForceUkf::new(cfg),
            Err(EstimatorError::InvalidConfig {
                field: "gyro_std",
                ..
            })
        ));
        let mut ukf = UavForceUkf::new(UavForceConfig::default()).unwrap();
        let meas = UavMeasurements::default();
        assert!(ukf.step(0.0, &UavCommand::thrust(1.0), &meas).is_err());
        assert!(ukf
            .step(0.01, &UavCommand::thrust(f64::NAN), &meas)
            .is_err());
        let bad = UavMeasurements {
            position: sample(Vector3::new(f64::NAN, 0.0, 0.0), 0.0, 0),
            ..Default::default()
        };
        assert!(matches!(
            ukf.step(0.01, &UavCommand::thrust(1.0), &bad),
            Err(EstimatorError::InvalidInput("position sample"))
        ));
    }
}
