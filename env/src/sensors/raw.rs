//! The file form of [`SensorConfig`]: a preset plus optional overrides, turned into complete
//! values on reading. Kept private so the public type always holds complete values.

use super::config::{SensorConfig, SensorSpec, UavSensorConfig};
use crate::error::EnvError;
use serde::{Deserialize, Deserializer};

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
struct RawObstacles {
    rate_hz: Option<f64>,
    range: Option<f64>,
    noise_std: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSensorConfig {
    preset: Option<String>,
    leader: Option<RawUav>,
    follower: Option<RawUav>,
    payload_imu: Option<RawImu>,
    obstacles: Option<RawObstacles>,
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
                EnvError::WorldFile(m) => format!("sensors.preset: {m}"),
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
        if let Some(r) = raw.obstacles {
            let o = &mut cfg.obstacles;
            o.rate_hz = r.rate_hz.or(o.rate_hz);
            o.range = r.range.or(o.range);
            o.noise_std = r.noise_std.unwrap_or(o.noise_std);
        }
        Ok(cfg)
    }
}

/// `[sensors]` reads through its file form: the preset, then the overrides.
impl<'de> Deserialize<'de> for SensorConfig {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        let raw = RawSensorConfig::deserialize(deserializer)?;
        SensorConfig::try_from(raw).map_err(serde::de::Error::custom)
    }
}
