//! Sensor models: every UAV's mocap/GPS position and velocity, attitude, gyro and accelerometer,
//! and the payload IMU at c1 that is wired to the leader only (paper, sec. IV).
//!
//! # Timing
//! A sensor samples at the end of a physics step whose index is a multiple of its period in
//! steps, `n = max(1, round(1 / (rate_hz * dt)))`. Counting steps instead of adding periods keeps
//! the sampling instants exact (no float drift). A rate that does not divide the physics rate is
//! rounded to the nearest whole number of steps: with dt = 1 ms, 300 Hz becomes every 3 steps,
//! i.e. 333.3 Hz ([`period_steps`], [`effective_rate`]). A rate above the physics rate samples
//! every step. Every sensor also samples once at construction (step 0, time 0), so the onboard
//! stacks never start from an empty measurement. A sample of step k is stamped `k * dt`, and
//! dropout windows are tested against that stamp, so neither drifts with a summed clock.
//!
//! # Noise
//! Additive zero-mean Gaussian noise with the configured standard deviation per axis, each sensor
//! drawing from its own stream (see [`SensorRngs`]). The attitude noise is a small random
//! rotation in the body frame: `q_m = q exp(delta / 2)`, `delta ~ N(0, std^2 I_3)` \[rad\], which is
//! the error-quaternion convention of the paper's USQUE filters. A standard deviation of zero
//! draws nothing and reports the truth bit-exactly.
//!
//! # Presets
//! - [`SensorConfig::paper`]: the paper's IMU noise (sec. VI, table of disturbances and noise):
//!   accelerometer N(0, 1), i.e. std 1 m/s^2 per axis; gyro printed "N(0,0081)", read as
//!   variance 0.0081 rad^2/s^2, std 0.09 rad/s. The paper is silent on the mocap and attitude
//!   noise; TandemLift uses values typical of OptiTrack and a PX4-class attitude estimate:
//!   position 0.002 m, velocity 0.01 m/s, attitude 0.005 rad. The payload IMU carries the same
//!   accelerometer and gyro noise as the UAVs' IMUs and 0.005 rad on its orientation.
//! - [`SensorConfig::none`]: noise-free, same rates.
//!
//! Default rates (both presets): position and velocity 100 Hz (mocap), attitude, gyro and
//! accelerometer 500 Hz (flight controller), payload IMU 200 Hz.

use crate::error::{EnvError, Result};
use crate::limits::{self, Range};
use crate::measurements::{PayloadImuMeasurements, Sample, UavMeasurements};
use crate::rng::{self, Rng};
use crate::truth::{GroundTruth, UavId};
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Rate and noise of one sensor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Sampling rate \[Hz\], rounded to a whole number of physics steps.
    pub rate_hz: f64,
    /// Standard deviation of the additive noise, per axis, in the sensor's unit.
    pub noise_std: f64,
}

impl SensorSpec {
    /// Checks the rate and the noise (whose range depends on the sensor's unit) against
    /// [`crate::limits`].
    fn validate(&self, field: &str, noise: Range) -> Result<()> {
        limits::RATE_HZ.check(&format!("{field}.rate_hz"), self.rate_hz)?;
        noise.check(&format!("{field}.noise_std"), self.noise_std)?;
        Ok(())
    }
}

/// The sensors of one UAV.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavSensorConfig {
    /// World position \[m\].
    pub position: SensorSpec,
    /// World velocity [m/s].
    pub velocity: SensorSpec,
    /// Attitude; `noise_std` is the std of the small error rotation per axis \[rad\].
    pub attitude: SensorSpec,
    /// Body rates [rad/s].
    pub gyro: SensorSpec,
    /// Specific force in the body frame [m/s^2].
    pub accel: SensorSpec,
}

impl UavSensorConfig {
    /// The five sensors, for settings that apply to each alike.
    pub fn specs_mut(&mut self) -> [&mut SensorSpec; 5] {
        [
            &mut self.position,
            &mut self.velocity,
            &mut self.attitude,
            &mut self.gyro,
            &mut self.accel,
        ]
    }

    fn validate(&self, name: &str) -> Result<()> {
        self.position
            .validate(&format!("sensors.{name}.position"), limits::NOISE_POSITION)?;
        self.velocity
            .validate(&format!("sensors.{name}.velocity"), limits::NOISE_VELOCITY)?;
        self.attitude
            .validate(&format!("sensors.{name}.attitude"), limits::NOISE_ATTITUDE)?;
        self.gyro
            .validate(&format!("sensors.{name}.gyro"), limits::NOISE_GYRO)?;
        self.accel
            .validate(&format!("sensors.{name}.accel"), limits::NOISE_ACCEL)?;
        Ok(())
    }
}

/// The payload IMU at c1: one device, one rate, three outputs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadImuConfig {
    /// Sampling rate \[Hz\] of all three outputs.
    pub rate_hz: f64,
    /// Std of the orientation's small error rotation per axis \[rad\].
    pub orientation_std: f64,
    /// Std of the angular-rate noise [rad/s].
    pub gyro_std: f64,
    /// Std of the specific-force noise [m/s^2].
    pub accel_std: f64,
}

impl PayloadImuConfig {
    fn validate(&self) -> Result<()> {
        limits::RATE_HZ.check("sensors.payload_imu.rate_hz", self.rate_hz)?;
        limits::NOISE_ATTITUDE
            .check("sensors.payload_imu.orientation_std", self.orientation_std)?;
        limits::NOISE_GYRO.check("sensors.payload_imu.gyro_std", self.gyro_std)?;
        limits::NOISE_ACCEL.check("sensors.payload_imu.accel_std", self.accel_std)?;
        Ok(())
    }
}

/// Every sensor of the system.
///
/// In a scenario file the `[sensors]` table takes an optional `preset` (`"paper"`, the default,
/// or `"none"`) and optional per-sensor overrides of `rate_hz` / `noise_std`, for example
/// `[sensors.leader.accel] noise_std = 0.5`. Serialising writes every value out in full, which
/// parses back to the same configuration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawSensorConfig")]
pub struct SensorConfig {
    pub leader: UavSensorConfig,
    pub follower: UavSensorConfig,
    pub payload_imu: PayloadImuConfig,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self::paper()
    }
}

/// Default rates \[Hz\], see the module documentation.
pub const DEFAULT_MOCAP_RATE_HZ: f64 = 100.0;
pub const DEFAULT_IMU_RATE_HZ: f64 = 500.0;
pub const DEFAULT_PAYLOAD_IMU_RATE_HZ: f64 = 200.0;

impl SensorConfig {
    /// The paper's noise (sec. VI) plus documented mocap/attitude values; see the module docs.
    pub fn paper() -> Self {
        let uav = UavSensorConfig {
            position: SensorSpec {
                rate_hz: DEFAULT_MOCAP_RATE_HZ,
                noise_std: 0.002,
            },
            velocity: SensorSpec {
                rate_hz: DEFAULT_MOCAP_RATE_HZ,
                noise_std: 0.01,
            },
            attitude: SensorSpec {
                rate_hz: DEFAULT_IMU_RATE_HZ,
                noise_std: 0.005,
            },
            gyro: SensorSpec {
                rate_hz: DEFAULT_IMU_RATE_HZ,
                noise_std: 0.0081_f64.sqrt(),
            },
            accel: SensorSpec {
                rate_hz: DEFAULT_IMU_RATE_HZ,
                noise_std: 1.0,
            },
        };
        Self {
            leader: uav,
            follower: uav,
            payload_imu: PayloadImuConfig {
                rate_hz: DEFAULT_PAYLOAD_IMU_RATE_HZ,
                orientation_std: 0.005,
                gyro_std: 0.0081_f64.sqrt(),
                accel_std: 1.0,
            },
        }
    }

    /// Noise-free sensors at the default rates: every sample equals the truth at its stamp.
    pub fn none() -> Self {
        let mut c = Self::paper();
        for u in [&mut c.leader, &mut c.follower] {
            for s in u.specs_mut() {
                s.noise_std = 0.0;
            }
        }
        c.payload_imu.orientation_std = 0.0;
        c.payload_imu.gyro_std = 0.0;
        c.payload_imu.accel_std = 0.0;
        c
    }

    /// A preset by name: `paper` or `none`.
    pub fn preset(name: &str) -> Result<Self> {
        crate::params::preset(
            "sensor",
            name,
            [("paper", Self::paper), ("none", Self::none)],
        )
    }

    /// The configuration of one UAV's sensors.
    pub fn uav(&self, id: UavId) -> &UavSensorConfig {
        match id {
            UavId::Leader => &self.leader,
            UavId::Follower => &self.follower,
        }
    }

    /// Checks every rate and noise std against its range in [`crate::limits`].
    pub fn validate(&self) -> Result<()> {
        self.leader.validate("leader")?;
        self.follower.validate("follower")?;
        self.payload_imu.validate()
    }
}

// The file form of `SensorConfig`: a preset plus optional overrides. Kept private so the public
// type always holds complete values.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    rate_hz: Option<f64>,
    noise_std: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawUav {
    position: Option<RawSpec>,
    velocity: Option<RawSpec>,
    attitude: Option<RawSpec>,
    gyro: Option<RawSpec>,
    accel: Option<RawSpec>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawImu {
    rate_hz: Option<f64>,
    orientation_std: Option<f64>,
    gyro_std: Option<f64>,
    accel_std: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSensorConfig {
    preset: Option<String>,
    leader: Option<RawUav>,
    follower: Option<RawUav>,
    payload_imu: Option<RawImu>,
}

fn apply_spec(spec: &mut SensorSpec, raw: Option<RawSpec>) {
    if let Some(r) = raw {
        if let Some(v) = r.rate_hz {
            spec.rate_hz = v;
        }
        if let Some(v) = r.noise_std {
            spec.noise_std = v;
        }
    }
}

fn apply_uav(cfg: &mut UavSensorConfig, raw: Option<RawUav>) {
    if let Some(r) = raw {
        apply_spec(&mut cfg.position, r.position);
        apply_spec(&mut cfg.velocity, r.velocity);
        apply_spec(&mut cfg.attitude, r.attitude);
        apply_spec(&mut cfg.gyro, r.gyro);
        apply_spec(&mut cfg.accel, r.accel);
    }
}

impl TryFrom<RawSensorConfig> for SensorConfig {
    type Error = String;

    fn try_from(raw: RawSensorConfig) -> std::result::Result<Self, String> {
        let mut cfg = SensorConfig::preset(raw.preset.as_deref().unwrap_or("paper")).map_err(
            |e| match e {
                EnvError::Scenario(m) => format!("sensors.preset: {m}"),
                other => format!("sensors.preset: {other}"),
            },
        )?;
        apply_uav(&mut cfg.leader, raw.leader);
        apply_uav(&mut cfg.follower, raw.follower);
        if let Some(r) = raw.payload_imu {
            let p = &mut cfg.payload_imu;
            p.rate_hz = r.rate_hz.unwrap_or(p.rate_hz);
            p.orientation_std = r.orientation_std.unwrap_or(p.orientation_std);
            p.gyro_std = r.gyro_std.unwrap_or(p.gyro_std);
            p.accel_std = r.accel_std.unwrap_or(p.accel_std);
        }
        Ok(cfg)
    }
}

/// A named sensor, as used by dropout windows (`leader.position`, ..., `payload_imu`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SensorId {
    #[serde(rename = "leader.position")]
    LeaderPosition,
    #[serde(rename = "leader.velocity")]
    LeaderVelocity,
    #[serde(rename = "leader.attitude")]
    LeaderAttitude,
    #[serde(rename = "leader.gyro")]
    LeaderGyro,
    #[serde(rename = "leader.accel")]
    LeaderAccel,
    #[serde(rename = "follower.position")]
    FollowerPosition,
    #[serde(rename = "follower.velocity")]
    FollowerVelocity,
    #[serde(rename = "follower.attitude")]
    FollowerAttitude,
    #[serde(rename = "follower.gyro")]
    FollowerGyro,
    #[serde(rename = "follower.accel")]
    FollowerAccel,
    #[serde(rename = "payload_imu")]
    PayloadImu,
}

/// The five sensors of one UAV, in the order of [`UavMeasurements`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UavSensorKind {
    Position = 0,
    Velocity = 1,
    Attitude = 2,
    Gyro = 3,
    Accel = 4,
}

impl UavSensorKind {
    pub const ALL: [UavSensorKind; 5] = [
        UavSensorKind::Position,
        UavSensorKind::Velocity,
        UavSensorKind::Attitude,
        UavSensorKind::Gyro,
        UavSensorKind::Accel,
    ];
}

impl SensorId {
    pub const ALL: [SensorId; 11] = [
        SensorId::LeaderPosition,
        SensorId::LeaderVelocity,
        SensorId::LeaderAttitude,
        SensorId::LeaderGyro,
        SensorId::LeaderAccel,
        SensorId::FollowerPosition,
        SensorId::FollowerVelocity,
        SensorId::FollowerAttitude,
        SensorId::FollowerGyro,
        SensorId::FollowerAccel,
        SensorId::PayloadImu,
    ];

    /// The sensor's name in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            SensorId::LeaderPosition => "leader.position",
            SensorId::LeaderVelocity => "leader.velocity",
            SensorId::LeaderAttitude => "leader.attitude",
            SensorId::LeaderGyro => "leader.gyro",
            SensorId::LeaderAccel => "leader.accel",
            SensorId::FollowerPosition => "follower.position",
            SensorId::FollowerVelocity => "follower.velocity",
            SensorId::FollowerAttitude => "follower.attitude",
            SensorId::FollowerGyro => "follower.gyro",
            SensorId::FollowerAccel => "follower.accel",
            SensorId::PayloadImu => "payload_imu",
        }
    }

    /// The id of one UAV sensor.
    pub fn of_uav(uav: UavId, kind: UavSensorKind) -> SensorId {
        let base = match uav {
            UavId::Leader => 0,
            UavId::Follower => 5,
        };
        SensorId::ALL[base + kind as usize]
    }
}

/// Sampling period in physics steps for a rate: `max(1, round(1 / (rate_hz * dt)))`.
pub fn period_steps(rate_hz: f64, dt: f64) -> u64 {
    let n = (1.0 / (rate_hz * dt)).round();
    if n.is_finite() && n >= 1.0 {
        n as u64
    } else {
        1
    }
}

/// The rate actually realised after rounding the period to whole steps \[Hz\].
pub fn effective_rate(rate_hz: f64, dt: f64) -> f64 {
    1.0 / (period_steps(rate_hz, dt) as f64 * dt)
}

/// Sensor-noise streams derived from the master seed: each UAV (and the payload IMU) has its
/// `rng::stream` entry, and each sensor of it a child stream seeded from that entry's sequence,
/// so adding a sensor at the end never shifts the others' noise.
#[derive(Debug, Clone)]
pub struct SensorRngs {
    parent: Rng,
    next: u64,
}

impl SensorRngs {
    pub fn new(seed: u64, stream: u64) -> Self {
        Self {
            parent: Rng::new(seed, stream),
            next: 0,
        }
    }

    /// The next child stream.
    pub fn child(&mut self) -> Rng {
        let r = Rng::new(self.parent.next_u64(), self.next);
        self.next += 1;
        r
    }
}

/// Half-open windows [start, end) of simulation time during which a sensor reports nothing new.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dropouts(Vec<(f64, f64)>);

impl Dropouts {
    pub fn new(windows: Vec<(f64, f64)>) -> Self {
        Self(windows)
    }

    pub fn contains(&self, t: f64) -> bool {
        self.0.iter().any(|&(a, b)| t >= a && t < b)
    }
}

/// One sensor's schedule, noise stream and latest sample.
#[derive(Debug, Clone)]
struct Channel<T> {
    period: u64,
    std: f64,
    rng: Rng,
    dropouts: Dropouts,
    seq: u64,
    latest: Option<Sample<T>>,
}

impl<T: Copy> Channel<T> {
    fn new(rate_hz: f64, std: f64, dt: f64, rng: Rng, dropouts: Dropouts) -> Self {
        Self {
            period: period_steps(rate_hz, dt),
            std,
            rng,
            dropouts,
            seq: 0,
            latest: None,
        }
    }

    /// The channel of one sensor `spec`, its noise from the next child stream of `rngs`.
    fn of(spec: &SensorSpec, dt: f64, rngs: &mut SensorRngs, dropouts: Dropouts) -> Self {
        Self::new(spec.rate_hz, spec.noise_std, dt, rngs.child(), dropouts)
    }

    fn due(&self, step: u64, t: f64) -> bool {
        step.is_multiple_of(self.period) && !self.dropouts.contains(t)
    }

    fn push(&mut self, value: T, stamp: f64) {
        self.seq += 1;
        self.latest = Some(Sample {
            value,
            stamp,
            seq: self.seq,
        });
    }

    fn noisy_vector(&mut self, v: Vector3<f64>) -> Vector3<f64> {
        if self.std > 0.0 {
            v + self.rng.normal3(self.std)
        } else {
            v
        }
    }

    fn noisy_rotation(&mut self, q: UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        if self.std > 0.0 {
            q * UnitQuaternion::from_scaled_axis(self.rng.normal3(self.std))
        } else {
            q
        }
    }
}

/// The five sensors of one UAV (paper sec. IV-B: p^m, v^m, eps^m, w^m, plus the accelerometer).
#[derive(Debug, Clone)]
pub struct UavSensors {
    uav: UavId,
    dt: f64,
    position: Channel<Vector3<f64>>,
    velocity: Channel<Vector3<f64>>,
    attitude: Channel<UnitQuaternion<f64>>,
    gyro: Channel<Vector3<f64>>,
    accel: Channel<Vector3<f64>>,
}

impl UavSensors {
    /// Sensors of `uav`; `dropouts[kind as usize]` are the windows of each sensor. Noise streams
    /// come from `rng::stream::SENSOR_LEADER` / `SENSOR_FOLLOWER` of `seed`.
    pub fn new(
        uav: UavId,
        cfg: &UavSensorConfig,
        dt: f64,
        seed: u64,
        dropouts: [Dropouts; 5],
    ) -> Self {
        let stream = match uav {
            UavId::Leader => rng::stream::SENSOR_LEADER,
            UavId::Follower => rng::stream::SENSOR_FOLLOWER,
        };
        let mut rngs = SensorRngs::new(seed, stream);
        let [d_pos, d_vel, d_att, d_gyro, d_acc] = dropouts;
        // Struct fields are evaluated in the order written: the child streams go to position,
        // velocity, attitude, gyro, accel, as `SensorRngs` documents.
        Self {
            uav,
            dt,
            position: Channel::of(&cfg.position, dt, &mut rngs, d_pos),
            velocity: Channel::of(&cfg.velocity, dt, &mut rngs, d_vel),
            attitude: Channel::of(&cfg.attitude, dt, &mut rngs, d_att),
            gyro: Channel::of(&cfg.gyro, dt, &mut rngs, d_gyro),
            accel: Channel::of(&cfg.accel, dt, &mut rngs, d_acc),
        }
    }

    /// Samples every sensor that is due at physics step `step`, given the truth at the end of
    /// that step. Stamps and dropout windows use `step * dt`, not the plant's accumulated clock.
    pub fn sample(&mut self, step: u64, truth: &GroundTruth, gravity: f64) {
        let t = step as f64 * self.dt;
        let body = *truth.uav(self.uav);
        if self.position.due(step, t) {
            let v = self.position.noisy_vector(body.position);
            self.position.push(v, t);
        }
        if self.velocity.due(step, t) {
            let v = self.velocity.noisy_vector(body.velocity);
            self.velocity.push(v, t);
        }
        if self.attitude.due(step, t) {
            let q = self.attitude.noisy_rotation(body.orientation);
            self.attitude.push(q, t);
        }
        if self.gyro.due(step, t) {
            let v = self.gyro.noisy_vector(body.body_rates());
            self.gyro.push(v, t);
        }
        if self.accel.due(step, t) {
            let v = self.accel.noisy_vector(body.specific_force(gravity));
            self.accel.push(v, t);
        }
    }

    /// The latest samples.
    pub fn measurements(&self) -> UavMeasurements {
        UavMeasurements {
            position: self.position.latest,
            velocity: self.velocity.latest,
            attitude: self.attitude.latest,
            gyro: self.gyro.latest,
            accel: self.accel.latest,
        }
    }
}

/// The IMU fixed on the payload at c1 (paper sec. IV-C-2: a_c1^m feeds leader UKF 2).
///
/// It reports what a real IMU at c1 measures: the payload's orientation, its angular rate in the
/// payload frame, and the specific force of the point c1, `R_p^T (a_c1 + g e3)`. The acceleration
/// of c1 (which includes w' x r + w x (w x r) on top of the CoM acceleration) is the finite
/// difference of the plant's c1 velocity over the last physics step, which is exactly what the
/// plant integrated. At step 0 there is no previous velocity; the CoM acceleration stands in
/// (exact for the plant's initial state at rest).
#[derive(Debug, Clone)]
pub struct PayloadImu {
    period: u64,
    dt: f64,
    dropouts: Dropouts,
    orientation: Channel<UnitQuaternion<f64>>,
    gyro: Channel<Vector3<f64>>,
    accel: Channel<Vector3<f64>>,
    prev_c1_velocity: Option<Vector3<f64>>,
    c1_acceleration: Vector3<f64>,
}

impl PayloadImu {
    /// Noise streams come from `rng::stream::SENSOR_PAYLOAD_IMU` of `seed`.
    pub fn new(cfg: &PayloadImuConfig, dt: f64, seed: u64, dropouts: Dropouts) -> Self {
        let mut rngs = SensorRngs::new(seed, rng::stream::SENSOR_PAYLOAD_IMU);
        let none = Dropouts::default();
        Self {
            period: period_steps(cfg.rate_hz, dt),
            dt,
            dropouts,
            orientation: Channel::new(
                cfg.rate_hz,
                cfg.orientation_std,
                dt,
                rngs.child(),
                none.clone(),
            ),
            gyro: Channel::new(cfg.rate_hz, cfg.gyro_std, dt, rngs.child(), none.clone()),
            accel: Channel::new(cfg.rate_hz, cfg.accel_std, dt, rngs.child(), none),
            prev_c1_velocity: None,
            c1_acceleration: Vector3::zeros(),
        }
    }

    /// Tracks c1's acceleration; call with the truth at the end of every physics step.
    pub fn observe(&mut self, truth: &GroundTruth, dt: f64) {
        self.c1_acceleration = match self.prev_c1_velocity {
            Some(prev) => (truth.c1_velocity - prev) / dt,
            None => truth.payload.acceleration,
        };
        self.prev_c1_velocity = Some(truth.c1_velocity);
    }

    /// The true acceleration of c1 over the last step, world frame [m/s^2].
    pub fn c1_acceleration(&self) -> Vector3<f64> {
        self.c1_acceleration
    }

    /// Samples all three outputs if due at physics step `step` (after [`PayloadImu::observe`]).
    /// Stamps and dropout windows use `step * dt`, as for [`UavSensors::sample`].
    pub fn sample(&mut self, step: u64, truth: &GroundTruth, gravity: f64) {
        let t = step as f64 * self.dt;
        if !step.is_multiple_of(self.period) || self.dropouts.contains(t) {
            return;
        }
        let p = &truth.payload;
        let q = self.orientation.noisy_rotation(p.orientation);
        self.orientation.push(q, t);
        let w = self.gyro.noisy_vector(p.body_rates());
        self.gyro.push(w, t);
        let f = p
            .orientation
            .inverse_transform_vector(&(self.c1_acceleration + Vector3::new(0.0, 0.0, gravity)));
        let f = self.accel.noisy_vector(f);
        self.accel.push(f, t);
    }

    /// The latest samples.
    pub fn measurements(&self) -> PayloadImuMeasurements {
        PayloadImuMeasurements {
            orientation: self.orientation.latest,
            gyro: self.gyro.latest,
            accel: self.accel.latest,
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::truth::{BodyState, CableState};

    fn body(p: Vector3<f64>, q: UnitQuaternion<f64>, w: Vector3<f64>) -> BodyState {
        BodyState {
            position: p,
            orientation: q,
            velocity: Vector3::new(0.3, -0.2, 0.1),
            angular_velocity: w,
            acceleration: Vector3::new(0.5, 0.0, -1.0),
        }
    }

    /// A synthetic ground truth with distinct, tilted, rotating bodies.
    pub(crate) fn synthetic_truth(time: f64) -> GroundTruth {
        let cable = CableState {
            force_on_payload: Vector3::new(0.0, 0.0, 2.45),
            tension: 2.45,
            slack: false,
            span: 0.18,
        };
        let q = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.7);
        GroundTruth {
            time,
            leader: body(Vector3::new(1.0, 2.0, 3.0), q, Vector3::new(0.1, 0.2, 0.3)),
            follower: body(
                Vector3::new(-1.0, 0.5, 2.5),
                q.inverse(),
                Vector3::new(-0.3, 0.0, 0.2),
            ),
            payload: body(
                Vector3::new(0.0, 1.0, 2.0),
                UnitQuaternion::from_euler_angles(0.0, 0.0, 0.4),
                Vector3::new(0.0, 0.0, 0.5),
            ),
            c1_position: Vector3::new(0.5, 1.0, 2.0),
            c1_velocity: Vector3::new(0.1, 0.2, 0.0),
            c2_position: Vector3::new(-0.5, 1.0, 2.0),
            c2_velocity: Vector3::new(0.0, 0.0, 0.0),
            leader_cable: cable,
            follower_cable: cable,
            rotor_speeds: [[400.0; 4]; 2],
            crashed: false,
            non_finite: None,
        }
    }

    fn no_dropouts() -> [Dropouts; 5] {
        Default::default()
    }

    /// What the noise-free sensors of `uav` report at step 0 of `truth`.
    fn noiseless_sample(uav: UavId, seed: u64, truth: &GroundTruth) -> UavMeasurements {
        let cfg = SensorConfig::none();
        let mut s = UavSensors::new(uav, cfg.uav(uav), 1e-3, seed, no_dropouts());
        s.sample(0, truth, 9.81);
        s.measurements()
    }

    fn std_per_axis(errs: &[Vector3<f64>]) -> Vector3<f64> {
        let n = errs.len() as f64;
        let mean = errs.iter().sum::<Vector3<f64>>() / n;
        let var = errs
            .iter()
            .map(|e| (e - mean).component_mul(&(e - mean)))
            .sum::<Vector3<f64>>()
            / n;
        var.map(f64::sqrt)
    }

    #[test]
    fn paper_preset_reads_the_table() {
        let c = SensorConfig::paper();
        assert_eq!(c.leader.accel.noise_std, 1.0);
        assert!((c.leader.gyro.noise_std - 0.09).abs() < 1e-12);
        assert!((c.payload_imu.gyro_std.powi(2) - 0.0081).abs() < 1e-12);
        c.validate().unwrap();
        SensorConfig::none().validate().unwrap();
    }

    #[test]
    fn noise_statistics_match_configured_std() {
        let mut cfg = SensorConfig::paper().leader;
        // Every sensor every step, so that n samples take n steps.
        for s in cfg.specs_mut() {
            s.rate_hz = 1000.0;
        }
        cfg.position.noise_std = 0.002;
        cfg.attitude.noise_std = 0.02;
        let dt = 1e-3;
        let g = 9.81;
        let mut s = UavSensors::new(UavId::Leader, &cfg, dt, 42, no_dropouts());
        let n = 40_000;
        let mut e = [Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new()];
        for k in 0..n {
            let truth = synthetic_truth(k as f64 * dt);
            s.sample(k, &truth, g);
            let m = s.measurements();
            let b = truth.leader;
            e[0].push(m.position.unwrap().value - b.position);
            e[1].push(m.velocity.unwrap().value - b.velocity);
            e[2].push((b.orientation.inverse() * m.attitude.unwrap().value).scaled_axis());
            e[3].push(m.gyro.unwrap().value - b.body_rates());
            e[4].push(m.accel.unwrap().value - b.specific_force(g));
        }
        let want = [
            cfg.position.noise_std,
            cfg.velocity.noise_std,
            cfg.attitude.noise_std,
            cfg.gyro.noise_std,
            cfg.accel.noise_std,
        ];
        for (errs, std) in e.iter().zip(want) {
            let got = std_per_axis(errs);
            for i in 0..3 {
                assert!(
                    (got[i] / std - 1.0).abs() < 0.02,
                    "axis {i}: std {} vs {std}",
                    got[i]
                );
            }
        }
    }

    #[test]
    fn accelerometer_reports_specific_force_in_body_frame() {
        // At rest the specific force is +g e3 in the world; rolled +90 deg about x the body y
        // axis points up (R^T e3 = e2), so the accelerometer reads +g on its y axis.
        let mut truth = synthetic_truth(0.0);
        truth.leader.acceleration = Vector3::zeros();
        truth.leader.orientation =
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2);
        let f = noiseless_sample(UavId::Leader, 1, &truth)
            .accel
            .unwrap()
            .value;
        assert!((f - Vector3::new(0.0, 9.81, 0.0)).norm() < 1e-12, "{f}");
    }

    #[test]
    fn rates_round_to_whole_steps_and_sequence_counts() {
        assert_eq!(period_steps(100.0, 1e-3), 10);
        assert_eq!(period_steps(300.0, 1e-3), 3);
        assert_eq!(period_steps(5000.0, 1e-3), 1);
        assert!((effective_rate(300.0, 1e-3) - 1000.0 / 3.0).abs() < 1e-9);

        let cfg = SensorConfig::paper().follower; // position 100 Hz, gyro 500 Hz
        let dt = 1e-3;
        let mut s = UavSensors::new(UavId::Follower, &cfg, dt, 3, no_dropouts());
        let mut last_seq = 0;
        let mut changes = 0;
        for k in 0..=1000u64 {
            s.sample(k, &synthetic_truth(k as f64 * dt), 9.81);
            let p = s.measurements().position.unwrap();
            if p.seq != last_seq {
                assert_eq!(p.seq, last_seq + 1);
                assert_eq!(k % 10, 0, "sampled off-schedule at step {k}");
                assert_eq!(p.stamp, k as f64 * dt);
                last_seq = p.seq;
                changes += 1;
            }
        }
        // Steps 0, 10, ..., 1000: 101 samples over one second at 100 Hz.
        assert_eq!(changes, 101);
        assert_eq!(s.measurements().gyro.unwrap().seq, 501);
    }

    #[test]
    fn dropout_produces_no_new_samples() {
        let cfg = SensorConfig::paper().leader;
        let dt = 1e-3;
        let mut d = no_dropouts();
        d[UavSensorKind::Position as usize] = Dropouts::new(vec![(0.2, 0.5)]);
        let mut s = UavSensors::new(UavId::Leader, &cfg, dt, 3, d);
        let mut seq_at = Vec::new();
        for k in 0..=1000u64 {
            s.sample(k, &synthetic_truth(k as f64 * dt), 9.81);
            let m = s.measurements();
            seq_at.push((m.position.unwrap(), m.velocity.unwrap().seq));
        }
        // Before the window: 0..=190 (20 samples). Inside [0.2, 0.5): frozen.
        let frozen = seq_at[200].0;
        assert_eq!(frozen.seq, 20);
        assert!((frozen.stamp - 0.19).abs() < 1e-12);
        for (p, _) in &seq_at[200..500] {
            assert_eq!(*p, frozen);
        }
        // Resumes at 0.5 s; velocity was never interrupted.
        assert_eq!(seq_at[500].0.seq, 21);
        assert_eq!(seq_at[1000].0.seq, 21 + 50);
        assert_eq!(seq_at[1000].1, 101);
    }

    #[test]
    fn payload_imu_dropout_freezes_all_outputs() {
        let dt = 1e-3;
        let mut imu = PayloadImu::new(
            &SensorConfig::paper().payload_imu,
            dt,
            5,
            Dropouts::new(vec![(0.0, 0.1)]),
        );
        for k in 0..100u64 {
            let t = synthetic_truth(k as f64 * dt);
            imu.observe(&t, dt);
            imu.sample(k, &t, 9.81);
        }
        assert_eq!(imu.measurements(), PayloadImuMeasurements::default());
        let t = synthetic_truth(0.1);
        imu.observe(&t, dt);
        imu.sample(100, &t, 9.81);
        let m = imu.measurements();
        assert_eq!(m.accel.unwrap().seq, 1);
        assert_eq!(m.gyro.unwrap().seq, 1);
        assert_eq!(m.orientation.unwrap().stamp, 0.1);
    }

    #[test]
    fn payload_imu_measures_the_c1_point() {
        // c1 on a bar yawing at constant rate w about its fixed CoM, r = L/2 along x^B: the
        // centripetal acceleration w^2 r points from c1 to the CoM, so the IMU's x reads -w^2 r,
        // its z reads +g (specific force), and the CoM itself does not accelerate at all.
        let dt = 1e-4;
        let (w, r) = (2.0, 0.5);
        let mut imu = PayloadImu::new(
            &SensorConfig::none().payload_imu,
            dt,
            0,
            Dropouts::default(),
        );
        let period = period_steps(200.0, dt);
        let mut last = None;
        for k in 0..=2 * period {
            let t = k as f64 * dt;
            let th = w * t;
            let mut truth = synthetic_truth(t);
            truth.payload.orientation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), th);
            truth.payload.angular_velocity = Vector3::new(0.0, 0.0, w);
            truth.payload.acceleration = Vector3::zeros();
            truth.c1_velocity = w * r * Vector3::new(-th.sin(), th.cos(), 0.0);
            imu.observe(&truth, dt);
            imu.sample(k, &truth, 9.81);
            last = imu.measurements().accel;
        }
        let f = last.unwrap().value;
        let want = Vector3::new(-w * w * r, 0.0, 9.81);
        assert!((f - want).norm() < 1e-3 * w * w * r, "{f} vs {want}");
    }

    #[test]
    fn preset_none_is_exact_and_rejects_bad_values() {
        let truth = synthetic_truth(0.0);
        let m = noiseless_sample(UavId::Follower, 9, &truth);
        assert_eq!(m.position.unwrap().value, truth.follower.position);
        assert_eq!(m.attitude.unwrap().value, truth.follower.orientation);
        assert_eq!(m.gyro.unwrap().value, truth.follower.body_rates());

        let invalid = |edit: fn(&mut SensorConfig)| {
            crate::error::invalid_after(SensorConfig::paper(), edit, SensorConfig::validate)
        };
        let e = invalid(|c| c.follower.gyro.rate_hz = 0.0);
        assert!(e.contains("sensors.follower.gyro.rate_hz"), "{e}");
        let e = invalid(|c| c.payload_imu.accel_std = -1.0);
        assert!(
            e.contains("sensors.payload_imu.accel_std") && e.contains("-1"),
            "{e}"
        );
        let mut c = SensorConfig::paper();
        c.leader.position.noise_std = f64::NAN;
        assert!(c.validate().is_err());
    }

    #[test]
    fn sensor_ids_round_trip_their_names() {
        for id in SensorId::ALL {
            #[derive(Deserialize)]
            struct W {
                s: SensorId,
            }
            let w: W = toml::from_str(&format!("s = \"{}\"", id.name())).unwrap();
            assert_eq!(w.s, id);
        }
        assert_eq!(
            SensorId::of_uav(UavId::Follower, UavSensorKind::Gyro),
            SensorId::FollowerGyro
        );
    }
}
