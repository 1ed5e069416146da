//! The onboard estimators of sec. IV.

pub mod payload;
pub mod uav_force;
