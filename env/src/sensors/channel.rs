//! What every sensor shares: its sampling schedule in whole physics steps, its noise stream and
//! its dropout windows.

use super::config::SensorSpec;
use super::timing::period_steps;
use crate::measurements::Sample;
use crate::rng::Rng;
use nalgebra::{UnitQuaternion, Vector3};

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
pub(super) struct Channel<T> {
    period: u64,
    std: f64,
    rng: Rng,
    dropouts: Dropouts,
    seq: u64,
    pub(super) latest: Option<Sample<T>>,
}

impl<T: Copy> Channel<T> {
    pub(super) fn new(rate_hz: f64, std: f64, dt: f64, rng: Rng, dropouts: Dropouts) -> Self {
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
    pub(super) fn of(
        spec: &SensorSpec,
        dt: f64,
        rngs: &mut SensorRngs,
        dropouts: Dropouts,
    ) -> Self {
        Self::new(spec.rate_hz, spec.noise_std, dt, rngs.child(), dropouts)
    }

    pub(super) fn due(&self, step: u64, t: f64) -> bool {
        step.is_multiple_of(self.period) && !self.dropouts.contains(t)
    }

    pub(super) fn push(&mut self, value: T, stamp: f64) {
        self.seq += 1;
        self.latest = Some(Sample {
            value,
            stamp,
            seq: self.seq,
        });
    }

    pub(super) fn noisy_vector(&mut self, v: Vector3<f64>) -> Vector3<f64> {
        if self.std > 0.0 {
            v + self.rng.normal3(self.std)
        } else {
            v
        }
    }

    pub(super) fn noisy_rotation(&mut self, q: UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        if self.std > 0.0 {
            q * UnitQuaternion::from_scaled_axis(self.rng.normal3(self.std))
        } else {
            q
        }
    }
}
