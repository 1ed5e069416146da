//! The crate's error: every failure of a part, with the part named.

use thiserror::Error;

/// An error of the baseline: invalid configuration or input, or a numerical failure.
#[derive(Debug, Error)]
pub enum BaselineError {
    #[error(transparent)]
    Env(#[from] tandemlift_env::EnvError),
    #[error("estimator: {0}")]
    Estimator(#[from] crate::estimators::uav_force::EstimatorError),
    #[error("leader controller: {0}")]
    Leader(#[from] crate::leader_control::LeaderControlError),
    #[error("follower controller: {0}")]
    Follower(#[from] crate::follower_control::FollowerControlError),
    #[error("geometric controller: {0}")]
    Geometric(#[from] crate::geometric::GeometricError),
    #[error("minimum-snap trajectory: {0}")]
    MinSnap(#[from] crate::minsnap::MinSnapError),
    #[error("planning: {0}")]
    Plan(crate::planning::PlanError),
    #[error("invalid argument `{field}`: {reason}")]
    Invalid { field: String, reason: String },
}

/// A planning error, except that a bad planning field is an invalid argument like any other.
impl From<crate::planning::PlanError> for BaselineError {
    fn from(e: crate::planning::PlanError) -> Self {
        match e {
            crate::planning::PlanError::InvalidSpec { field, reason } => {
                Self::Invalid { field, reason }
            }
            other => Self::Plan(other),
        }
    }
}
