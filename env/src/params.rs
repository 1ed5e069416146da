//! Physical parameters of the plant: the multirotors, the bar payload and its cables, the world.
//!
//! Units are SI throughout. Frames: world z up, gravity along -z; UAV body frame x forward, y left,
//! z along the thrust; payload body frame x^B along the bar from c2 (follower end) to c1 (leader
//! end), so that r_{c2/p} = [-L/2, 0, 0] as in the paper (sec. III-B).

use crate::error::{self, EnvError, Result};
use crate::limits;
use serde::{Deserialize, Serialize};

/// An X-configured quadrotor (rotor model f = k w^2, eq 57 of the paper).
///
/// Default: the RotorS `hummingbird` model (rotors_description/urdf/hummingbird.xacro and
/// rotors_gazebo/resource/hummingbird.yaml): mass 0.68 kg, inertia diag(0.007, 0.007, 0.012) kg m^2,
/// arm 0.17 m, motor constant 8.54858e-6 N s^2, moment constant 0.016 m, motor time constants
/// 0.0125 s up and 0.025 s down, maximum rotor speed 838 rad/s. RotorS mounts the hummingbird's
/// rotors in a "+"; TandemLift mounts the same rotors on the same arms in an "X" (arms at 45 deg).
/// Chosen over RotorS's iris, whose published inertia breaks the triangle inequality.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QuadParams {
    /// Total mass \[kg\].
    pub mass: f64,
    /// Principal moments of inertia about body x, y, z [kg m^2].
    #[serde(deserialize_with = "crate::limits::de::inertia")]
    pub inertia: [f64; 3],
    /// Distance from the centre of mass to each rotor \[m\].
    pub arm_length: f64,
    /// Thrust constant k in f = k w^2 [N s^2 / rad^2].
    pub motor_constant: f64,
    /// Drag-torque to thrust ratio c in tau = c f \[m\].
    pub moment_constant: f64,
    /// Motor time constant when speeding up \[s\].
    pub time_constant_up: f64,
    /// Motor time constant when slowing down \[s\].
    pub time_constant_down: f64,
    /// Maximum rotor speed [rad/s]; commands and states saturate there.
    pub max_rotor_speed: f64,
    /// Linear body drag coefficient [N s/m]: F = -c (v - v_wind). Zero disables drag.
    pub linear_drag: f64,
    /// Cable attachment point in the UAV body frame \[m\].
    #[serde(deserialize_with = "crate::limits::de::attach_offset")]
    pub attach_offset: [f64; 3],
}

impl Default for QuadParams {
    fn default() -> Self {
        Self::rotors_hummingbird()
    }
}

impl QuadParams {
    /// The RotorS hummingbird (see the type's documentation).
    pub fn rotors_hummingbird() -> Self {
        Self {
            mass: 0.68,
            inertia: [0.007, 0.007, 0.012],
            arm_length: 0.17,
            motor_constant: 8.54858e-6,
            moment_constant: 0.016,
            time_constant_up: 0.0125,
            time_constant_down: 0.025,
            max_rotor_speed: 838.0,
            linear_drag: 0.0,
            attach_offset: [0.0, 0.0, 0.0],
        }
    }

    /// Maximum thrust of one rotor \[N\].
    pub fn max_rotor_thrust(&self) -> f64 {
        self.motor_constant * self.max_rotor_speed * self.max_rotor_speed
    }

    /// Checks every field against its range in [`crate::limits`]; `name` prefixes the field
    /// names in errors (e.g. "plant.leader": a field is named by its key path in a scenario file).
    pub fn validate(&self, name: &str) -> Result<()> {
        limits::QUAD_MASS.check(&format!("{name}.mass"), self.mass)?;
        for (i, v) in self.inertia.iter().enumerate() {
            limits::QUAD_INERTIA.check(&format!("{name}.inertia[{i}]"), *v)?;
        }
        error::inertia(
            &format!("{name}.inertia"),
            self.inertia[0],
            self.inertia[1],
            self.inertia[2],
        )?;
        limits::ARM_LENGTH.check(&format!("{name}.arm_length"), self.arm_length)?;
        limits::MOTOR_CONSTANT.check(&format!("{name}.motor_constant"), self.motor_constant)?;
        limits::MOMENT_CONSTANT.check(&format!("{name}.moment_constant"), self.moment_constant)?;
        limits::MOTOR_TIME_CONSTANT
            .check(&format!("{name}.time_constant_up"), self.time_constant_up)?;
        limits::MOTOR_TIME_CONSTANT.check(
            &format!("{name}.time_constant_down"),
            self.time_constant_down,
        )?;
        limits::MAX_ROTOR_SPEED.check(&format!("{name}.max_rotor_speed"), self.max_rotor_speed)?;
        limits::LINEAR_DRAG.check(&format!("{name}.linear_drag"), self.linear_drag)?;
        for (i, v) in self.attach_offset.iter().enumerate() {
            limits::ATTACH_OFFSET.check(&format!("{name}.attach_offset[{i}]"), *v)?;
        }
        Ok(())
    }
}

/// The bar payload and its two cables (paper, tables of simulation and experiment parameters).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PayloadParams {
    /// Payload mass m_p \[kg\].
    pub mass: f64,
    /// Yaw inertia I_zz about the centre of mass [kg m^2] (used as the paper gives it).
    pub izz: f64,
    /// Roll inertia about the bar's own axis [kg m^2]; the paper is silent, a thin bar has little.
    pub ixx: f64,
    /// Bar length L between c1 and c2 \[m\].
    pub length: f64,
    /// Leader cable length l1 \[m\].
    pub cable_leader: f64,
    /// Follower cable length l2 \[m\].
    pub cable_follower: f64,
}

impl Default for PayloadParams {
    fn default() -> Self {
        Self::simulation()
    }
}

impl PayloadParams {
    /// The paper's simulation parameters: m_p 0.5 kg, I_zz 0.083 kg m^2, L 1 m, l1 = l2 = 0.18 m.
    pub fn simulation() -> Self {
        Self {
            mass: 0.5,
            izz: 0.083,
            ixx: 1e-3,
            length: 1.0,
            cable_leader: 0.18,
            cable_follower: 0.18,
        }
    }

    /// The paper's experiment parameters: m_p 0.5 kg, I_zz 0.1053 kg m^2, L 1.59 m, l1 = l2 = 0.2 m.
    pub fn experiment() -> Self {
        Self {
            mass: 0.5,
            izz: 0.1053,
            ixx: 1e-3,
            length: 1.59,
            cable_leader: 0.2,
            cable_follower: 0.2,
        }
    }

    /// A preset by name: `simulation` or `experiment`.
    pub fn preset(name: &str) -> Result<Self> {
        preset(
            "payload",
            name,
            [
                ("simulation", Self::simulation),
                ("experiment", Self::experiment),
            ],
        )
    }

    /// Principal inertia of the bar [I_xx, I_yy, I_zz]: a bar has I_yy = I_zz.
    pub fn principal_inertia(&self) -> [f64; 3] {
        [self.ixx, self.izz, self.izz]
    }

    /// Checks every field against its range in [`crate::limits`], and that the bar's principal
    /// moments (ixx, izz, izz) are those of a rigid body (ixx <= 2 izz).
    pub fn validate(&self) -> Result<()> {
        limits::PAYLOAD_MASS.check("plant.payload.mass", self.mass)?;
        limits::PAYLOAD_INERTIA.check("plant.payload.izz", self.izz)?;
        limits::PAYLOAD_INERTIA.check("plant.payload.ixx", self.ixx)?;
        let [a, b, c] = self.principal_inertia();
        error::inertia("plant.payload.inertia (ixx, izz, izz)", a, b, c)?;
        limits::PAYLOAD_LENGTH.check("plant.payload.length", self.length)?;
        limits::PAYLOAD_LENGTH.check("plant.payload.cable_leader", self.cable_leader)?;
        limits::PAYLOAD_LENGTH.check("plant.payload.cable_follower", self.cable_follower)?;
        Ok(())
    }
}

/// Everything needed to build the plant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// Physics step \[s\].
    pub dt: f64,
    /// Rapier solver iterations per step.
    pub solver_iterations: usize,
    /// Gravitational acceleration magnitude [m/s^2], acting along -z.
    pub gravity: f64,
    /// Detect crashes against a ground plane at z = 0.
    pub ground: bool,
    pub leader: QuadParams,
    pub follower: QuadParams,
    pub payload: PayloadParams,
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            dt: 1e-3,
            solver_iterations: 4,
            gravity: 9.81,
            ground: true,
            leader: QuadParams::default(),
            follower: QuadParams::default(),
            payload: PayloadParams::default(),
        }
    }
}

impl PlantConfig {
    /// Checks every field against its range in [`crate::limits`].
    pub fn validate(&self) -> Result<()> {
        limits::DT.check("plant.dt", self.dt)?;
        // usize -> f64 is exact far beyond the range's bound of 64.
        limits::SOLVER_ITERATIONS
            .check("plant.solver_iterations", self.solver_iterations as f64)?;
        limits::GRAVITY.check("plant.gravity", self.gravity)?;
        self.leader.validate("plant.leader")?;
        self.follower.validate("plant.follower")?;
        self.payload.validate()?;
        Ok(())
    }
}

/// A preset's name and the configuration it stands for.
pub(crate) type Preset<'a, T> = (&'a str, fn() -> T);

/// The preset `name` of one kind of configuration (`kind`: `"payload"`, `"sensor"`) among its
/// two `presets`, or the error a scenario file's unknown preset name gets.
pub(crate) fn preset<T>(kind: &str, name: &str, presets: [Preset<'_, T>; 2]) -> Result<T> {
    match presets.iter().find(|(n, _)| *n == name) {
        Some((_, make)) => Ok(make()),
        None => Err(EnvError::WorldFile(format!(
            "unknown {kind} preset `{name}` (expected `{}` or `{}`)",
            presets[0].0, presets[1].0
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        PlantConfig::default().validate().unwrap();
        let c = PlantConfig {
            payload: PayloadParams::experiment(),
            ..Default::default()
        };
        c.validate().unwrap();
    }

    #[test]
    fn impossible_parameters_name_the_field() {
        type Spoil = fn(&mut PlantConfig);
        let cases: [(Spoil, &str); 4] = [
            (|c| c.payload.mass = -1.0, "payload.mass"),
            (|c| c.payload.cable_follower = 0.0, "payload.cable_follower"),
            (
                |c| c.leader.inertia = [0.0347, 0.0458, 0.0977],
                "leader.inertia",
            ),
            (
                |c| c.follower.motor_constant = f64::NAN,
                "follower.motor_constant",
            ),
        ];
        for (spoil, field) in cases {
            let mut c = PlantConfig::default();
            spoil(&mut c);
            let e = c.validate().unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
    }
}
