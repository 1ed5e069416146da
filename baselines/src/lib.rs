//! The paper's method (Wu, Yang, Cheng: "Cooperative Transportation of UAVs Without Inter-UAV
//! Communication") as TandemLift's baseline policy, and nothing else: the UKFs, the controllers,
//! minimum snap, the planners and the two onboard stacks that combine them. What is flown and
//! scored (the closed loop, scenarios, metrics, the RL tasks) is `tandemlift-tasks`; see
//! `docs/ARCHITECTURE.md`.
//!
//! This crate depends on `tandemlift-env` without its `world` feature: it can name sensor
//! measurements and vehicle parameters, never the simulator's ground truth.

pub mod attitude;
mod check;
pub mod curvature;
pub mod error;
pub mod estimators;
pub mod follower_control;
pub mod formation_control;
pub mod gain_rule;
pub mod gains;
pub mod geometric;
pub mod leader_control;
pub mod minsnap;
pub mod planning;
pub mod reference;
pub mod stack;
pub mod ukf;

pub use error::BaselineError;
