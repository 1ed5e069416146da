//! The IMU fixed on the payload at c1, wired to the leader only.

use super::channel::{Channel, Dropouts, SensorRngs};
use super::config::PayloadImuConfig;
use super::timing::period_steps;
#[cfg(doc)]
use super::uav::UavSensors;
use crate::measurements::PayloadImuMeasurements;
use crate::rng;
use crate::truth::GroundTruth;
use nalgebra::{UnitQuaternion, Vector3};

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
mod tests {
    use super::super::tests::synthetic_truth;
    use super::super::SensorConfig;
    use super::*;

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
}
