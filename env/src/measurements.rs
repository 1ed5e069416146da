//! What the onboard sensors report: the only inputs the onboard stacks may read.
//!
//! Each field is the latest sample of that sensor and its sequence number; a consumer runs its
//! measurement update only when the number changed. `None` until the first sample, and a sensor
//! in a dropout window produces no new sample (the number stays).

use nalgebra::{UnitQuaternion, Vector2, Vector3};

/// A sample with the time it was taken and a counter that increases with every new sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<T> {
    pub value: T,
    /// Simulation time of the sample \[s\].
    pub stamp: f64,
    /// Incremented at every new sample of this sensor.
    pub seq: u64,
}

/// The sensors carried by one UAV.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UavMeasurements {
    /// Own position, world frame \[m\] (motion capture or GPS).
    pub position: Option<Sample<Vector3<f64>>>,
    /// Own velocity, world frame [m/s].
    pub velocity: Option<Sample<Vector3<f64>>>,
    /// Own attitude, body-to-world (flight controller estimate).
    pub attitude: Option<Sample<UnitQuaternion<f64>>>,
    /// Own body rates, body frame [rad/s] (gyro).
    pub gyro: Option<Sample<Vector3<f64>>>,
    /// Own specific force, body frame [m/s^2] (accelerometer).
    pub accel: Option<Sample<Vector3<f64>>>,
}

/// The IMU fixed on the payload at c1, wired to the leader only.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PayloadImuMeasurements {
    /// Payload attitude, body-to-world.
    pub orientation: Option<Sample<UnitQuaternion<f64>>>,
    /// Payload angular rate, payload body frame [rad/s].
    pub gyro: Option<Sample<Vector3<f64>>>,
    /// Specific force at c1, payload body frame [m/s^2].
    pub accel: Option<Sample<Vector3<f64>>>,
}

/// What the leader's onboard computer receives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LeaderInputs {
    pub own: UavMeasurements,
    pub payload_imu: PayloadImuMeasurements,
}

/// What the follower's onboard computer receives: its own sensors and nothing else.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FollowerInputs {
    pub own: UavMeasurements,
}

/// An obstacle as the leader's obstacle sensor reports it: an axis-aligned box [min, max] in the
/// horizontal plane, with the id the sensor keeps for it from one scan to the next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleBox {
    pub id: usize,
    /// Lower-left corner, world frame \[m\].
    pub min: Vector2<f64>,
    /// Upper-right corner, world frame \[m\].
    pub max: Vector2<f64>,
}

/// What the leader's obstacle sensor reports: its latest scan, every obstacle it saw then, in a
/// fixed order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObstacleMeasurements {
    pub scan: Option<Sample<Vec<ObstacleBox>>>,
}
