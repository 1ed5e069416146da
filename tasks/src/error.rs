//! The crate's error: a failure of the world, of the baseline, or an invalid argument.

use tandemlift_baselines::BaselineError;
use tandemlift_env::EnvError;
use thiserror::Error;

/// An error of a task: invalid configuration or input, or a failure of the world or a stack.
#[derive(Debug, Error)]
pub enum TaskError {
    #[error(transparent)]
    Env(#[from] EnvError),
    #[error(transparent)]
    Baseline(#[from] BaselineError),
    #[error("{0}")]
    UnknownScenario(String),
    #[error("invalid argument `{field}`: {reason}")]
    Invalid { field: String, reason: String },
    /// A failure inside one sub-environment of a batch.
    #[error("sub-env {index}: {source}")]
    SubEnv {
        index: usize,
        source: Box<TaskError>,
    },
}

impl TaskError {
    /// An invalid argument `field`.
    pub fn invalid(field: &str, reason: impl Into<String>) -> Self {
        Self::Invalid {
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// Whether the caller passed a bad value (an unknown name, a value out of range), as opposed
    /// to a file that cannot be read or a failure while flying: bindings raise `ValueError` for it.
    pub fn is_invalid_argument(&self) -> bool {
        matches!(
            self,
            Self::Invalid { .. }
                | Self::UnknownScenario(_)
                | Self::Baseline(BaselineError::Invalid { .. })
        )
    }
}

/// The baseline's part errors reach a task through [`BaselineError`], which names the part.
macro_rules! via_baseline {
    ($($t:ty),*) => {$(
        impl From<$t> for TaskError {
            fn from(e: $t) -> Self {
                Self::Baseline(e.into())
            }
        }
    )*};
}

via_baseline!(
    tandemlift_baselines::minsnap::MinSnapError,
    tandemlift_baselines::leader_control::LeaderControlError,
    tandemlift_baselines::planning::PlanError
);
