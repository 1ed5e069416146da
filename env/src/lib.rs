//! TandemLift's physical system: two quadrotors carrying a rigid bar by two cables, simulated with
//! Rapier (rigid bodies and rope joints), with rotor models, noisy sensors and disturbances.
//!
//! - [`params`]: physical parameters and presets, validated.
//! - [`plant`]: the Rapier world, stepped at the physics rate.
//! - [`rotor`]: motor dynamics and the X-quadrotor allocation matrix (eqs 56-57).
//! - [`truth`]: ground truth, for tests, rewards and metrics only.
//! - [`measurements`]: what sensors report, the only input of the onboard stacks.
//! - [`sensors`], [`disturbance`], [`wind`]: sensor models, disturbances, Dryden wind.
//! - [`scenario`]: the TOML scenario file (plant, sensors, disturbances).
//! - [`sim`]: plant + disturbances + sensors, one object stepped by the closed loop.

pub mod disturbance;
pub mod error;
pub mod measurements;
pub mod params;
pub mod plant;
pub mod rng;
pub mod rotor;
pub mod scenario;
pub mod sensors;
pub mod sim;
pub mod truth;
pub mod wind;

pub use error::{EnvError, Result};
pub use measurements::{
    FollowerInputs, LeaderInputs, PayloadImuMeasurements, Sample, UavMeasurements,
};
pub use params::{PayloadParams, PlantConfig, QuadParams};
pub use truth::{BodyId, BodyState, CableState, GroundTruth, UavId};
