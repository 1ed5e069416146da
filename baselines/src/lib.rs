//! The paper's method (Wu, Yang, Cheng: "Cooperative Transportation of UAVs Without Inter-UAV
//! Communication") as TandemLift's baseline policy. See `docs/ARCHITECTURE.md`.

pub mod attitude;
pub mod closed_loop;
pub mod curvature;
pub mod error;
pub mod estimators;
pub mod follower_control;
pub mod gains;
pub mod geometric;
pub mod leader_control;
pub mod metrics;
pub mod minsnap;
pub mod planning;
pub mod reference;
pub mod regression;
pub mod rl;
pub mod scenarios;
pub mod stack;
pub mod trace;
pub mod ukf;

pub use error::BaselineError;
