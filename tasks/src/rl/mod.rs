//! The reinforcement-learning episode core: one learned UAV on the closed loop, the other flown by
//! the paper's baseline stack. The Python module `tandemlift._core` exposes [`batch::Batch`] and
//! `tandemlift.envs` wraps it as Gymnasium and SB3 environments.
//!
//! - [`agent`]: the Agent layer, the learned UAV's settings ([`Agent`]);
//! - [`config`]: the keywords that fix an environment (its Task and its Agent), their defaults
//!   and checks;
//! - [`random`]: the random training scenario;
//! - [`observation`]: each role's observation layout and builders;
//! - [`action`]: what an action means;
//! - [`reward`]: the rewards and their terms;
//! - [`ending`]: why an episode ended, as a code ([`ending::EndReason`]) and its table;
//! - [`mod@env`]: one environment's episode lifecycle ([`TandemEnv`]);
//! - [`batch`]: N environments stepped together, with autoreset and seeding;
//! - [`spec`]: what an environment declares about each of its agents ([`spec::EnvSpec`]).

pub mod action;
pub mod agent;
pub mod batch;
pub mod config;
pub mod ending;
pub mod env;
pub mod episode;
pub mod observation;
pub mod random;
pub mod reward;
pub mod role;
pub mod spec;
pub mod team;

pub use action::ACTION_DIM;
pub use agent::Agent;
pub use config::{ActionMode, DisturbanceChoice, EnvConfig, Role, RANDOM_SCENARIO};
pub use ending::{EndReason, END_REASONS};
pub use env::{StepInfo, StepResult, TandemEnv, INFO_DIM, INFO_KEYS};
pub use observation::OBS_LIMIT;
pub use random::RandomScenarioConfig;
