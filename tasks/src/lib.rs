//! What TandemLift flies and scores, built on the world (`tandemlift-env`) and the paper's method
//! (`tandemlift-baselines`): the closed loop with its world events, collision and failure checks;
//! the scenarios; metrics and traces; the regression gate; the ground-truth ablation; and the RL
//! episode core with its batch. See `docs/ARCHITECTURE.md`.

pub mod ablation;
pub mod closed_loop;
pub mod error;
pub mod metrics;
pub mod regression;
pub mod rl;
pub mod scenarios;
pub mod trace;

pub use error::TaskError;
