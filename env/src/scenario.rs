//! The TOML scenario file: plant, sensors and disturbances of one run.
//!
//! Every table rejects unknown keys, so a misspelt key is an error that names it (toml's message
//! also gives the line). Every section and key is optional; an empty file is the default
//! scenario: the paper's simulation payload, the `paper` sensors and no disturbance. A complete
//! example (all values shown are the defaults unless marked):
//!
//! ```toml
//! [plant]
//! dt = 0.001                  # physics step [s]
//! solver_iterations = 4
//! gravity = 9.81
//! ground = true
//! payload_preset = "simulation"   # or "experiment"; or give a full [plant.payload] table instead
//!
//! [plant.leader]              # any QuadParams field; the rest keeps the RotorS hummingbird values
//! mass = 0.68
//! linear_drag = 0.0
//!
//! [sensors]
//! preset = "paper"            # or "none" (noise-free); tables below override single values
//!
//! [sensors.leader.accel]
//! rate_hz = 500.0
//! noise_std = 1.0             # std per axis [m/s^2]
//!
//! [sensors.payload_imu]
//! rate_hz = 200.0
//! accel_std = 1.0
//!
//! [disturbance.leader_force]
//! variance = 0.5              # the paper's sigma, read as a variance [N^2] (not a default)
//! hold = 0.01                 # zero-order hold [s]
//! axes = "xy"
//!
//! [disturbance.wind]
//! mean = [1.0, 0.0, 0.0]      # [m/s] (not a default)
//! sigma = [0.4, 0.4, 0.2]     # Dryden intensities u, v, w [m/s] (not a default)
//! length_scale = [15.3, 15.3, 2.0]
//! airspeed = 1.0
//!
//! [[disturbance.impulses]]    # (not a default)
//! time = 5.0
//! impulse = [0.2, 0.0, 0.0]   # on the payload, world frame [N s]
//!
//! [[disturbance.dropouts]]    # (not a default)
//! sensor = "leader.position"  # leader.{position,velocity,attitude,gyro,accel}, follower.*, payload_imu
//! start = 3.0
//! end = 3.5
//! ```
//!
//! `[plant]` is read through a mirror of `PlantConfig` so that it can take `payload_preset`;
//! giving both `payload_preset` and `[plant.payload]` is an error (which one wins would be a
//! guess). Serialising a scenario writes the payload out in full, which parses back unchanged.

use crate::disturbance::DisturbanceConfig;
use crate::error::{EnvError, Result};
use crate::params::{PayloadParams, PlantConfig, QuadParams};
use crate::sensors::SensorConfig;
use serde::{Deserialize, Deserializer, Serialize};
use std::path::Path;

/// One run's plant, sensors and disturbances.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    #[serde(deserialize_with = "plant_from_file")]
    pub plant: PlantConfig,
    pub sensors: SensorConfig,
    pub disturbance: DisturbanceConfig,
    /// `[task]`, what is flown in this world: read by `tandemlift-tasks`, passed over here.
    #[serde(default, skip_serializing)]
    pub task: serde::de::IgnoredAny,
}

// `[plant]` as written in a file. Mirrors `PlantConfig` field for field (keep in step with it).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PlantFile {
    dt: Option<f64>,
    solver_iterations: Option<usize>,
    gravity: Option<f64>,
    ground: Option<bool>,
    leader: Option<QuadParams>,
    follower: Option<QuadParams>,
    payload_preset: Option<String>,
    payload: Option<PayloadParams>,
}

fn plant_from_file<'de, D: Deserializer<'de>>(d: D) -> std::result::Result<PlantConfig, D::Error> {
    use serde::de::Error;
    let f = PlantFile::deserialize(d)?;
    let mut c = PlantConfig::default();
    if let Some(v) = f.dt {
        c.dt = v;
    }
    if let Some(v) = f.solver_iterations {
        c.solver_iterations = v;
    }
    if let Some(v) = f.gravity {
        c.gravity = v;
    }
    if let Some(v) = f.ground {
        c.ground = v;
    }
    if let Some(v) = f.leader {
        c.leader = v;
    }
    if let Some(v) = f.follower {
        c.follower = v;
    }
    c.payload = match (f.payload_preset, f.payload) {
        (Some(_), Some(_)) => {
            return Err(D::Error::custom(
                "plant: give either `payload_preset` or a `[plant.payload]` table, not both",
            ))
        }
        (Some(name), None) => PayloadParams::preset(&name).map_err(|e| {
            let msg = match e {
                EnvError::Scenario(m) => m,
                other => other.to_string(),
            };
            D::Error::custom(format!("plant.payload_preset: {msg}"))
        })?,
        (None, Some(p)) => p,
        (None, None) => PayloadParams::default(),
    };
    Ok(c)
}

impl Scenario {
    /// Parses and validates a scenario. Syntax errors, unknown keys and wrong types give
    /// `EnvError::Scenario` with toml's message (key and line); bad values give the typed error
    /// of [`Scenario::validate`].
    pub fn from_toml_str(s: &str) -> Result<Scenario> {
        let sc: Scenario = toml::from_str(s).map_err(|e| EnvError::Scenario(e.to_string()))?;
        sc.validate()?;
        Ok(sc)
    }

    /// Reads, parses and validates a scenario file.
    pub fn from_file(path: &Path) -> Result<Scenario> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| EnvError::Scenario(format!("cannot read {}: {e}", path.display())))?;
        Self::from_toml_str(&text).map_err(|e| match e {
            EnvError::Scenario(m) => EnvError::Scenario(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// The scenario as TOML; [`Scenario::from_toml_str`] reads it back to an equal value.
    pub fn to_toml_string(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| EnvError::Scenario(format!("cannot serialise: {e}")))
    }

    /// Checks the plant (`PlantConfig::validate`), the sensors and the disturbances.
    pub fn validate(&self) -> Result<()> {
        self.plant.validate()?;
        self.sensors.validate()?;
        self.disturbance.validate()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::disturbance::{DropoutWindow, ImpulseConfig};
    use crate::sensors::SensorId;

    #[test]
    fn empty_file_is_the_default_scenario() {
        let s = Scenario::from_toml_str("").unwrap();
        assert_eq!(s, Scenario::default());
        assert_eq!(s.sensors, SensorConfig::paper());
    }

    #[test]
    fn round_trip_keeps_every_value() {
        let mut s = Scenario {
            sensors: SensorConfig::none(),
            disturbance: DisturbanceConfig::paper_run(3).unwrap(),
            ..Scenario::default()
        };
        s.plant.payload = PayloadParams::experiment();
        s.plant.leader.linear_drag = 0.1;
        s.sensors.follower.velocity.rate_hz = 50.0;
        s.disturbance.wind.mean = [1.0, -0.5, 0.0];
        s.disturbance.wind.sigma = [0.3, 0.2, 0.1];
        s.disturbance.impulses.push(ImpulseConfig {
            time: 2.0,
            impulse: [0.0, 0.3, 0.0],
        });
        s.disturbance.dropouts.push(DropoutWindow {
            sensor: SensorId::FollowerGyro,
            start: 1.0,
            end: 1.25,
        });
        let text = s.to_toml_string().unwrap();
        let back = Scenario::from_toml_str(&text).unwrap();
        assert_eq!(back, s, "{text}");
    }

    #[test]
    fn presets_and_overrides() {
        let s = Scenario::from_toml_str(
            r#"
            [plant]
            payload_preset = "experiment"
            [sensors]
            preset = "none"
            [sensors.leader.accel]
            noise_std = 0.5
            "#,
        )
        .unwrap();
        assert_eq!(s.plant.payload, PayloadParams::experiment());
        assert_eq!(s.sensors.leader.accel.noise_std, 0.5);
        assert_eq!(s.sensors.leader.accel.rate_hz, 500.0);
        assert_eq!(s.sensors.follower.accel.noise_std, 0.0);
        // A partial [plant.payload] fills in from the simulation payload.
        let s = Scenario::from_toml_str("[plant.payload]\nmass = 0.8\n").unwrap();
        assert_eq!(s.plant.payload.mass, 0.8);
        assert_eq!(s.plant.payload.length, 1.0);
    }

    fn scenario_error(text: &str) -> String {
        match Scenario::from_toml_str(text) {
            Err(EnvError::Scenario(m)) => m,
            other => panic!("expected a scenario error, got {other:?}"),
        }
    }

    #[test]
    fn unknown_keys_are_named() {
        for (text, key) in [
            ("[plant]\ndtt = 0.001\n", "dtt"),
            ("[plant.leader]\nmas = 1.0\n", "mas"),
            ("[plant.payload]\nlenght = 1.0\n", "lenght"),
            ("[sensors.leader.gyro]\nnoise = 0.1\n", "noise"),
            ("[sensors.payload_imu]\nrate = 100.0\n", "rate"),
            ("[disturbance.leader_force]\nsigma = 1.0\n", "sigma"),
            ("[disturbance.wind]\nmeans = [0.0, 0.0, 0.0]\n", "means"),
            ("[[disturbance.dropouts]]\nsensor = \"leader.position\"\nstart = 1.0\nend = 2.0\nx = 1\n", "x"),
            ("[disturbanse]\n", "disturbanse"),
        ] {
            let m = scenario_error(text);
            assert!(m.contains(&format!("`{key}`")), "{key}: {m}");
        }
        let m = scenario_error(
            "[[disturbance.dropouts]]\nsensor = \"leader.pos\"\nstart = 0.0\nend = 1.0\n",
        );
        assert!(m.contains("leader.pos"), "{m}");
        let m = scenario_error("[plant]\npayload_preset = \"heavy\"\n");
        assert!(m.contains("heavy"), "{m}");
        let m = scenario_error(
            "[plant]\npayload_preset = \"experiment\"\n[plant.payload]\nmass = 1.0\n",
        );
        assert!(m.contains("payload_preset"), "{m}");
        let m = scenario_error("[sensors]\npreset = \"noisy\"\n");
        assert!(m.contains("noisy"), "{m}");
        // Malformed syntax reports the line.
        let m = scenario_error("[plant]\ndt = \n");
        assert!(m.contains("line 2") || m.contains("2 |"), "{m}");
    }

    #[test]
    fn bad_values_are_typed_errors_naming_the_field() {
        for (text, field) in [
            (
                "[disturbance.leader_force]\nvariance = -1.0\n",
                "disturbance.leader_force.variance",
            ),
            (
                "[sensors.follower.position]\nrate_hz = 0.0\n",
                "sensors.follower.position.rate_hz",
            ),
            (
                "[sensors.leader.gyro]\nnoise_std = nan\n",
                "sensors.leader.gyro.noise_std",
            ),
            (
                "[[disturbance.dropouts]]\nsensor = \"payload_imu\"\nstart = 2.0\nend = 1.0\n",
                "disturbance.dropouts[0].end",
            ),
            ("[plant]\ndt = -0.001\n", "plant.dt"),
            ("[plant.payload]\nmass = nan\n", "payload.mass"),
            (
                "[disturbance.wind]\nairspeed = 0.0\n",
                "disturbance.wind.airspeed",
            ),
        ] {
            let e = Scenario::from_toml_str(text).unwrap_err();
            assert!(!matches!(e, EnvError::Scenario(_)), "{field}: untyped {e}");
            assert!(e.to_string().contains(field), "{field}: {e}");
        }
    }

    #[test]
    fn shipped_scenario_files_parse() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|e| e == "toml") {
                Scenario::from_file(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                n += 1;
            }
        }
        assert!(
            n >= 4,
            "expected the shipped scenarios in {}",
            dir.display()
        );
        let s = Scenario::from_file(&dir.join("noise2.toml")).unwrap();
        assert_eq!(s.disturbance, DisturbanceConfig::paper_run(2).unwrap());
        assert_eq!(s.sensors, SensorConfig::paper());
    }
}
