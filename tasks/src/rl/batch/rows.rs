//! The rows a batch step writes: the caller's buffers, and each sub-env's row kept in fixed
//! arrays between its step and the copy into them.

use crate::rl::action::MAX_ACTION_DIM;
use crate::rl::env::SHARED_INFO_DIM;
use crate::rl::episode::TEAM_OBS_DIM;
use crate::rl::observation::FLIGHT_LAYOUT;
use crate::scenarios::limits::MAX_MESSAGE_SIZE;

/// The most agents of any environment kind.
pub(super) const MAX_AGENTS: usize = 2;
/// The longest row of observations of any environment kind (both agents below `payload_force`,
/// with the longest learned channel).
pub(super) const MAX_ROW_OBS: usize =
    TEAM_OBS_DIM + MAX_AGENTS * (FLIGHT_LAYOUT.len() + MAX_MESSAGE_SIZE + 1);
/// The longest row of info of any environment kind (each agent's baseline action with its
/// message and, below `payload_force`, its stack's own command).
pub(super) const MAX_ROW_INFO: usize =
    SHARED_INFO_DIM + MAX_AGENTS * (2 * MAX_ACTION_DIM + MAX_MESSAGE_SIZE);

/// Where a batch step writes its results: one row (or entry) per sub-environment.
pub struct StepOutput<'a> {
    /// (N, obs_dim), row-major.
    pub obs: &'a mut [f32],
    /// (N, agents), row-major.
    pub rewards: &'a mut [f64],
    pub terminated: &'a mut [bool],
    pub truncated: &'a mut [bool],
    /// (N, info_dim), row-major.
    pub info: &'a mut [f64],
    /// Same-step autoreset only: the ended episodes' last observations, (N, obs_dim).
    pub final_obs: Option<&'a mut [f32]>,
    /// Same-step autoreset only: which rows were reset in this step.
    pub reset: Option<&'a mut [bool]>,
}

/// A reset sub-env's first observation and info (no allocation per row).
pub(super) type ResetRow = ([f32; MAX_ROW_OBS], [f64; MAX_ROW_INFO]);

/// What one sub-environment's step produced; the first `obs_dim`, `agents` and `info_dim`
/// entries of the arrays are the row's.
pub(super) struct Outcome {
    pub(super) obs: [f32; MAX_ROW_OBS],
    pub(super) rewards: [f64; MAX_AGENTS],
    pub(super) terminated: bool,
    pub(super) truncated: bool,
    pub(super) info: [f64; MAX_ROW_INFO],
    /// The ended episode's last observation (same-step autoreset only).
    pub(super) final_obs: Option<[f32; MAX_ROW_OBS]>,
    pub(super) reason: Option<String>,
}

impl Outcome {
    pub(super) fn new() -> Self {
        Self {
            obs: [0.0; MAX_ROW_OBS],
            rewards: [0.0; MAX_AGENTS],
            terminated: false,
            truncated: false,
            info: [0.0; MAX_ROW_INFO],
            final_obs: None,
            reason: None,
        }
    }

    /// Back to [`Outcome::new`]'s values, in place.
    pub(super) fn clear(&mut self) {
        self.obs.fill(0.0);
        self.rewards.fill(0.0);
        self.terminated = false;
        self.truncated = false;
        self.info.fill(0.0);
        self.final_obs = None;
        self.reason = None;
    }
}
