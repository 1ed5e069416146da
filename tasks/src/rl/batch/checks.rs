//! The checks of a batch's input, made before any sub-env moves, and its errors named by
//! sub-env.

use super::autoreset::Autoreset;
use super::rows::{RowDims, StepOutput};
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

/// The buffers of a reset of `n` sub-envs.
pub(super) fn check_reset(
    n: usize,
    dims: RowDims,
    seeds: &[Option<u64>],
    mask: Option<&[bool]>,
    obs: &[f32],
    info: &[f64],
) -> Result<(), TaskError> {
    check_len("seeds", seeds.len(), n)?;
    if let Some(m) = mask {
        check_len("reset_mask", m.len(), n)?;
    }
    check_len("obs", obs.len(), n * dims.obs)?;
    check_len("info", info.len(), n * dims.info)
}

/// The input and buffers of a step of `n` sub-envs whose rows take `row_actions` actions, the
/// actions finite.
pub(super) fn check_step(
    n: usize,
    dims: RowDims,
    row_actions: usize,
    autoreset: Autoreset,
    (actions, baseline): (&[f32], &[bool]),
    out: &StepOutput<'_>,
) -> Result<(), TaskError> {
    check_len("actions", actions.len(), n * row_actions)?;
    check_len("baseline", baseline.len(), dims.agents)?;
    check_len("obs", out.obs.len(), n * dims.obs)?;
    check_len("rewards", out.rewards.len(), n * dims.agents)?;
    check_len("terminated", out.terminated.len(), n)?;
    check_len("truncated", out.truncated.len(), n)?;
    check_len("info", out.info.len(), n * dims.info)?;
    let same_step = autoreset == Autoreset::SameStep;
    if same_step != out.final_obs.is_some() || same_step != out.reset.is_some() {
        return Err(TaskError::invalid(
            "final_obs",
            "same-step autoreset needs the final_obs and autoreset buffers, the others neither",
        ));
    }
    if let Some(f) = &out.final_obs {
        check_len("final_obs", f.len(), n * dims.obs)?;
    }
    if let Some(a) = &out.reset {
        check_len("autoreset", a.len(), n)?;
    }
    if let Some(j) = actions.iter().position(|v| !v.is_finite()) {
        return Err(TaskError::invalid(
            "actions",
            format!(
                "action ({}, {}) is {}: actions must be finite",
                j / row_actions,
                j % row_actions,
                non_finite_name(actions[j])
            ),
        ));
    }
    Ok(())
}

/// A non-finite float as Python prints it, for error messages.
fn non_finite_name(v: f32) -> &'static str {
    if v.is_nan() {
        "nan"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}
