//! The Agent layer: the learned UAV of an environment, what its action means, what it is
//! rewarded for and what it observes. The keywords that set it are listed with the rest in
//! [`super::config::EnvConfig::keywords`].

use super::role::Role;
use crate::error::TaskError;
use crate::scenarios::limits::{outside, Range};
use tandemlift_baselines::leader_control::ForceBounds;

/// Outer periods an environment step may last: one period to a hundred seconds at 100 Hz.
pub const ACTION_REPEAT: std::ops::RangeInclusive<usize> = 1..=10_000;
/// A `replace` or `residual` force bound: a millinewton to ten kilonewtons.
pub const FORCE_BOUND: Range = Range::new(1e-3, 1e4, "N");

fn invalid(field: &str, reason: impl Into<String>) -> TaskError {
    TaskError::invalid(field, reason)
}

/// How an action enters the learned UAV's payload-level force.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActionMode {
    /// The action is the force (`ForceOverride::Replace`).
    Replace,
    /// The action is added to the baseline controller's force (`ForceOverride::Residual`).
    Residual,
}

impl ActionMode {
    /// `"replace"` or `"residual"`.
    pub fn parse(s: &str) -> Result<Self, TaskError> {
        match s {
            "replace" => Ok(ActionMode::Replace),
            "residual" => Ok(ActionMode::Residual),
            other => Err(invalid(
                "action_mode",
                format!("`{other}`: expected `replace` or `residual`"),
            )),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            ActionMode::Replace => "replace",
            ActionMode::Residual => "residual",
        }
    }
}

/// The learned UAV of an environment.
#[derive(Debug, Clone, PartialEq)]
pub struct Agent {
    pub role: Role,
    pub action_mode: ActionMode,
    /// Outer periods per environment step.
    pub action_repeat: usize,
    /// Ground-truth observations in the same layout (ablations only).
    pub privileged: bool,
    /// Follower: average its reward with the leader's tracking terms.
    pub team_reward: bool,
    /// The leader's `Replace` range \[N\].
    pub leader_bounds: ForceBounds,
    /// The follower's `Replace` range, +- per component \[N\].
    pub follower_bound: f64,
    /// The `Residual` range, +- per component \[N\].
    pub residual_bound: f64,
}

impl Agent {
    /// Defaults for a role: `Replace`, 5 periods per step, the experiment's force bounds.
    pub fn new(role: Role) -> Self {
        Self {
            role,
            action_mode: ActionMode::Replace,
            action_repeat: 5,
            privileged: false,
            team_reward: false,
            leader_bounds: ForceBounds::experiment(),
            follower_bound: 2.0,
            residual_bound: 1.0,
        }
    }

    /// Checks every field against its range ([`ACTION_REPEAT`], [`FORCE_BOUND`]; the leader's
    /// box by `ForceBounds::validate`), in the wording of the task layer's range errors.
    pub fn validate(&self) -> Result<(), TaskError> {
        if !ACTION_REPEAT.contains(&self.action_repeat) {
            return Err(invalid(
                "action_repeat",
                format!(
                    "must be in {}..={}, got {}",
                    ACTION_REPEAT.start(),
                    ACTION_REPEAT.end(),
                    self.action_repeat
                ),
            ));
        }
        self.leader_bounds
            .validate()
            .map_err(|e| invalid("leader_bounds", e.to_string()))?;
        for (name, v) in [
            ("follower_bound", self.follower_bound),
            ("residual_bound", self.residual_bound),
        ] {
            if let Some(why) = outside(FORCE_BOUND, v) {
                return Err(invalid(name, why));
            }
        }
        Ok(())
    }
}
