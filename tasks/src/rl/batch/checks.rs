//! The checks of a batch's input, and its errors named by sub-env.

use crate::error::TaskError;

pub(super) fn check_len(name: &str, got: usize, want: usize) -> Result<(), TaskError> {
    if got != want {
        return Err(TaskError::invalid(
            name,
            format!("has {got} elements, expected {want}"),
        ));
    }
    Ok(())
}

/// An error of sub-environment `index`, with the index in its message.
pub(super) fn in_sub_env(index: usize, e: TaskError) -> TaskError {
    match e {
        TaskError::Invalid { field, reason } => TaskError::Invalid {
            field,
            reason: format!("sub-env {index}: {reason}"),
        },
        other => TaskError::SubEnv {
            index,
            source: Box::new(other),
        },
    }
}

/// A non-finite float as Python prints it, for error messages.
pub(super) fn non_finite_name(v: f32) -> &'static str {
    if v.is_nan() {
        "nan"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}
