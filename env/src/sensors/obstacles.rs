//! The leader's obstacle sensor (paper sec. VII: the leader detects the obstacles it replans
//! around): at its rate it reports every obstacle of the world within its range of the leader
//! UAV, each as an axis-aligned box with a stable id, its corners with additive Gaussian noise
//! from its own stream (`rng::stream::SENSOR_OBSTACLES`).
//!
//! The world (which obstacles exist at a time) is the task's, not the plant's: the closed loop
//! hands the sensor the obstacles present at each of its samples, as the plant's truth is handed
//! to the other sensors. With [`ObstacleSensorConfig::every_period`] and no range or noise it
//! reports exactly the obstacles present, at every outer period of the leader's stack.

use super::timing::period_steps;
use crate::error::Result;
use crate::limits;
use crate::measurements::{ObstacleBox, ObstacleMeasurements, Sample};
use crate::rng::{self, Rng};
use crate::truth::GroundTruth;
use nalgebra::Vector2;

/// Rate, range and noise of the obstacle sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObstacleSensorConfig {
    /// Sampling rate \[Hz\], rounded to a whole number of physics steps.
    pub rate_hz: f64,
    /// Largest horizontal distance \[m\] from the leader UAV to a box that the sensor sees (None:
    /// every obstacle of the world).
    pub range: Option<f64>,
    /// Std of the noise on each corner coordinate \[m\].
    pub noise_std: f64,
}

impl ObstacleSensorConfig {
    /// A noise-free sensor without a range limit that samples once every `period` \[s\]: with
    /// the leader stack's outer period it reports, at each outer step, the obstacles present.
    pub fn every_period(period: f64) -> Self {
        Self {
            rate_hz: 1.0 / period,
            range: None,
            noise_std: 0.0,
        }
    }

    /// Checks the rate, the range and the noise; errors name `sensors.obstacles.<field>`.
    pub fn validate(&self) -> Result<()> {
        limits::RATE_HZ.check("sensors.obstacles.rate_hz", self.rate_hz)?;
        if let Some(r) = self.range {
            limits::OBSTACLE_RANGE.check("sensors.obstacles.range", r)?;
        }
        limits::NOISE_POSITION.check("sensors.obstacles.noise_std", self.noise_std)?;
        Ok(())
    }
}

/// The obstacle sensor as a world file sets it (`[sensors.obstacles]`): its rate (None: once
/// every outer period of the leader's stack, when the stack reads it), its range and its noise.
/// The default, every outer period with no range and no noise, reports exactly the obstacles
/// present.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct ObstacleSensorSettings {
    /// Sampling rate \[Hz\]; None: the leader's outer rate.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// Largest horizontal distance \[m\] from the leader UAV to a box it sees; None: any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range: Option<f64>,
    /// Std of the noise on each corner coordinate \[m\].
    pub noise_std: f64,
}

impl ObstacleSensorSettings {
    /// The sensor's configuration for a leader whose outer period is `period` \[s\].
    pub fn config(&self, period: f64) -> ObstacleSensorConfig {
        ObstacleSensorConfig {
            rate_hz: self.rate_hz.unwrap_or(1.0 / period),
            range: self.range,
            noise_std: self.noise_std,
        }
    }

    /// Checks what is given; errors name `sensors.obstacles.<field>`.
    pub fn validate(&self) -> Result<()> {
        if let Some(r) = self.rate_hz {
            limits::RATE_HZ.check("sensors.obstacles.rate_hz", r)?;
        }
        // The outer rate stands in for an absent rate (it is valid whatever the period).
        ObstacleSensorConfig {
            rate_hz: self.rate_hz.unwrap_or(100.0),
            range: self.range,
            noise_std: self.noise_std,
        }
        .validate()
    }
}

/// The obstacle sensor carried by the leader.
#[derive(Debug, Clone)]
pub struct ObstacleSensor {
    period: u64,
    dt: f64,
    range: Option<f64>,
    std: f64,
    rng: Rng,
    seq: u64,
    latest: Option<Sample<Vec<ObstacleBox>>>,
}

/// Horizontal distance from `p` to the box [min, max] (0 inside it) \[m\].
fn distance_to_box(p: Vector2<f64>, min: Vector2<f64>, max: Vector2<f64>) -> f64 {
    let dx = (min.x - p.x).max(p.x - max.x).max(0.0);
    let dy = (min.y - p.y).max(p.y - max.y).max(0.0);
    dx.hypot(dy)
}

impl ObstacleSensor {
    /// The sensor of `cfg` at physics step `dt`, its noise from `seed`'s obstacle-sensor stream.
    pub fn new(cfg: &ObstacleSensorConfig, dt: f64, seed: u64) -> Result<Self> {
        cfg.validate()?;
        Ok(Self {
            period: period_steps(cfg.rate_hz, dt),
            dt,
            range: cfg.range,
            std: cfg.noise_std,
            rng: Rng::new(seed, rng::stream::SENSOR_OBSTACLES),
            seq: 0,
            latest: None,
        })
    }

    /// Samples if due at physics step `step`: the obstacles of `present` (those that exist now,
    /// in a fixed order) within range of the leader UAV of `truth`. A noisy corner pair that
    /// crosses is put back in order, so a reported box is never inverted.
    pub fn sample(&mut self, step: u64, truth: &GroundTruth, present: &[ObstacleBox]) {
        if !step.is_multiple_of(self.period) {
            return;
        }
        let at = truth.leader.position.xy();
        let mut seen = Vec::with_capacity(present.len());
        for o in present {
            if self
                .range
                .is_some_and(|r| distance_to_box(at, o.min, o.max) > r)
            {
                continue;
            }
            seen.push(self.noisy(o));
        }
        self.seq += 1;
        self.latest = Some(Sample {
            value: seen,
            stamp: step as f64 * self.dt,
            seq: self.seq,
        });
    }

    fn noisy(&mut self, o: &ObstacleBox) -> ObstacleBox {
        if self.std <= 0.0 {
            return *o;
        }
        let s = self.std;
        let (a, b) = (
            o.min + Vector2::new(s * self.rng.normal(), s * self.rng.normal()),
            o.max + Vector2::new(s * self.rng.normal(), s * self.rng.normal()),
        );
        ObstacleBox {
            id: o.id,
            min: a.inf(&b),
            max: a.sup(&b),
        }
    }

    /// The latest scan.
    pub fn measurements(&self) -> ObstacleMeasurements {
        ObstacleMeasurements {
            scan: self.latest.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::synthetic_truth;
    use super::*;

    fn boxes() -> Vec<ObstacleBox> {
        // The leader of `synthetic_truth` is at (1, 2).
        vec![
            ObstacleBox {
                id: 0,
                min: Vector2::new(2.0, 2.0),
                max: Vector2::new(3.0, 3.0),
            },
            ObstacleBox {
                id: 4,
                min: Vector2::new(10.0, -1.0),
                max: Vector2::new(11.0, 0.0),
            },
        ]
    }

    #[test]
    fn without_range_or_noise_it_reports_what_is_present_at_its_rate() {
        let dt = 1e-3;
        let mut s = ObstacleSensor::new(&ObstacleSensorConfig::every_period(0.01), dt, 3).unwrap();
        assert_eq!(s.measurements(), ObstacleMeasurements::default());
        let truth = synthetic_truth(0.0);
        for step in 0..=20 {
            s.sample(step, &truth, &boxes());
        }
        let scan = s.measurements().scan.unwrap();
        // Steps 0, 10 and 20.
        assert_eq!(scan.seq, 3);
        assert_eq!(scan.stamp, 0.02);
        assert_eq!(scan.value, boxes());
        s.sample(30, &truth, &[]);
        assert!(s.measurements().scan.unwrap().value.is_empty());
    }

    #[test]
    fn range_is_measured_from_the_leader_to_the_box() {
        let cfg = ObstacleSensorConfig {
            range: Some(1.5),
            ..ObstacleSensorConfig::every_period(0.01)
        };
        let mut s = ObstacleSensor::new(&cfg, 1e-3, 3).unwrap();
        s.sample(0, &synthetic_truth(0.0), &boxes());
        let seen = s.measurements().scan.unwrap().value;
        assert_eq!(seen.iter().map(|o| o.id).collect::<Vec<_>>(), vec![0]);
        assert_eq!(
            distance_to_box(Vector2::new(1.0, 2.0), seen[0].min, seen[0].max),
            1.0
        );
    }

    #[test]
    fn noise_comes_from_its_own_stream_and_keeps_boxes_in_order() {
        let cfg = ObstacleSensorConfig {
            noise_std: 0.3,
            ..ObstacleSensorConfig::every_period(0.001)
        };
        let truth = synthetic_truth(0.0);
        let tiny = [ObstacleBox {
            id: 1,
            min: Vector2::new(0.0, 0.0),
            max: Vector2::new(0.01, 0.01),
        }];
        let run = |seed| {
            let mut s = ObstacleSensor::new(&cfg, 1e-3, seed).unwrap();
            let mut errs = Vec::new();
            for step in 0..4000 {
                s.sample(step, &truth, &tiny);
                let o = s.measurements().scan.unwrap().value[0];
                assert!(o.min.x <= o.max.x && o.min.y <= o.max.y);
                errs.push(o.min.x + o.max.x - 0.01);
            }
            errs
        };
        let a = run(7);
        assert_eq!(a, run(7));
        assert_ne!(a, run(8));
        // The sum of two corner errors has std sqrt(2) * 0.3 whatever their order.
        let var = a.iter().map(|e| e * e).sum::<f64>() / a.len() as f64;
        assert!(
            (var.sqrt() / (0.3 * 2f64.sqrt()) - 1.0).abs() < 0.05,
            "{var}"
        );
    }

    #[test]
    fn bad_settings_name_the_field() {
        let bad = |edit: fn(&mut ObstacleSensorConfig)| {
            let mut c = ObstacleSensorConfig::every_period(0.01);
            edit(&mut c);
            ObstacleSensor::new(&c, 1e-3, 0).unwrap_err().to_string()
        };
        assert!(bad(|c| c.rate_hz = 0.0).contains("sensors.obstacles.rate_hz"));
        assert!(bad(|c| c.range = Some(-1.0)).contains("sensors.obstacles.range"));
        assert!(bad(|c| c.noise_std = f64::NAN).contains("sensors.obstacles.noise_std"));
    }
}
