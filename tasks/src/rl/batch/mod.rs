//! N environments stepped together: the semantics of the vector envs (autoreset, seeding, whole
//! input checked before any sub-environment moves), in Rust so that `cargo test` covers them. The
//! same batch steps single-agent environments ([`Batch`]) and team environments ([`TeamBatch`]).
//!
//! # Worlds and threads
//! By default ([`Worlds::Shared`]) the batch is cut into one chunk of consecutive sub-envs per
//! rayon thread, and each chunk's plants live in one Rapier world
//! ([`tandemlift_env::shared_world`]): Rapier's fixed cost of a step is paid once per chunk. A
//! chunk is stepped by one thread, the chunks in parallel: for every physics step the thread
//! runs each of its sub-envs up to that step (at a period's start the stacks' outer steps:
//! sensors read, UKFs, payload-level control; when due the flight controllers; then the plant's
//! half of the step), steps the world once, and finishes each sub-env's step (ground truth,
//! sensors). So the per-sub-env work runs in parallel across chunks, and nothing waits on another
//! thread within a step. A reset moves the new episode's plant into its sub-env's slot in place
//! (no world is rebuilt); a plant that cannot share its chunk's world (another dt, solver
//! iteration count, gravity or control period) keeps a world of its own and steps it itself.
//! [`Worlds::PerEnv`] keeps every plant in its own world of one slot, as a single env's, and
//! steps the sub-envs one task each, for comparison: each sub-env is a chunk of its own, so both
//! layouts run one step (`worlds.rs`).
//!
//! The sub-environments share no state but the world, in which their systems never touch; each
//! owns its random streams, and results are put back at their index, so sub-env `i` is the same
//! bits as a single environment seeded `s + i` whatever the number of threads, the chunks, the
//! batch size and the scenarios of its neighbours (the tests in `tests.rs` check it).

mod autoreset;
mod checks;
mod env_batch;
mod rows;
#[cfg(test)]
mod tests;
mod worlds;

pub use autoreset::Autoreset;
pub use env_batch::{Batch, EnvBatch, TeamBatch, STATE_DIM};
pub use rows::StepOutput;
#[cfg(test)]
pub(crate) use tests::on_threads;
pub use worlds::Worlds;
