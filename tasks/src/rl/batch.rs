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
//! [`Worlds::PerEnv`] keeps every plant in its own world and steps the sub-envs one task each,
//! for comparison.
//!
//! The sub-environments share no state but the world, in which their systems never touch; each
//! owns its random streams, and results are put back at their index, so sub-env `i` is the same
//! bits as a single environment seeded `s + i` whatever the number of threads, the chunks, the
//! batch size and the scenarios of its neighbours (the tests below check it).

use super::action::MAX_ACTION_DIM;
use super::env::{Agents, Env, RowOut, Single, SHARED_INFO_DIM};
use super::episode::TEAM_OBS_DIM;
use super::observation::FLIGHT_LAYOUT;
use super::team::Team;
use crate::error::TaskError;
use crate::scenarios::limits::MAX_MESSAGE_SIZE;
use rayon::prelude::*;
use tandemlift_env::shared_world::{SharedWorld, Slot};

/// When a sub-environment whose episode ended is reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autoreset {
    /// Gymnasium 1.x default: the next step ignores its action and resets.
    NextStep,
    /// SB3: the ending step resets at once; its last observation goes to `final_obs`.
    SameStep,
    /// Never: stepping an ended sub-environment is an error.
    Disabled,
}

impl Autoreset {
    /// `"next_step"`, `"same_step"` or `"disabled"`.
    pub fn parse(s: &str) -> Result<Self, TaskError> {
        match s {
            "next_step" => Ok(Self::NextStep),
            "same_step" => Ok(Self::SameStep),
            "disabled" => Ok(Self::Disabled),
            other => Err(TaskError::invalid(
                "autoreset",
                format!("`{other}`: expected `next_step`, `same_step` or `disabled`"),
            )),
        }
    }
}

/// Where a batch's plants live (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Worlds {
    /// One Rapier world per chunk of the batch, stepped once for all its plants (the default).
    Shared,
    /// A Rapier world per sub-environment.
    PerEnv,
}

impl Worlds {
    /// `"shared"` or `"per_env"`.
    pub fn parse(s: &str) -> Result<Self, TaskError> {
        match s {
            "shared" => Ok(Self::Shared),
            "per_env" => Ok(Self::PerEnv),
            other => Err(TaskError::invalid(
                "worlds",
                format!("`{other}`: expected `shared` or `per_env`"),
            )),
        }
    }

    /// The name [`Worlds::parse`] reads.
    pub fn name(self) -> &'static str {
        match self {
            Self::Shared => "shared",
            Self::PerEnv => "per_env",
        }
    }
}

/// The most agents of any environment kind.
const MAX_AGENTS: usize = 2;
/// The longest row of observations of any environment kind (both agents below `payload_force`,
/// with the longest learned channel).
const MAX_ROW_OBS: usize = TEAM_OBS_DIM + MAX_AGENTS * (FLIGHT_LAYOUT.len() + MAX_MESSAGE_SIZE + 1);
/// The longest row of info of any environment kind (each agent's baseline action with its
/// message and, below `payload_force`, its stack's own command).
const MAX_ROW_INFO: usize = SHARED_INFO_DIM + MAX_AGENTS * (2 * MAX_ACTION_DIM + MAX_MESSAGE_SIZE);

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
type ResetRow = ([f32; MAX_ROW_OBS], [f64; MAX_ROW_INFO]);

/// What one sub-environment's step produced; the first `obs_dim`, `agents` and `info_dim`
/// entries of the arrays are the row's.
struct Outcome {
    obs: [f32; MAX_ROW_OBS],
    rewards: [f64; MAX_AGENTS],
    terminated: bool,
    truncated: bool,
    info: [f64; MAX_ROW_INFO],
    /// The ended episode's last observation (same-step autoreset only).
    final_obs: Option<[f32; MAX_ROW_OBS]>,
    reason: Option<String>,
}

impl Outcome {
    fn new() -> Self {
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
    fn clear(&mut self) {
        self.obs.fill(0.0);
        self.rewards.fill(0.0);
        self.terminated = false;
        self.truncated = false;
        self.info.fill(0.0);
        self.final_obs = None;
        self.reason = None;
    }
}

/// How a sub-env's step starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Start {
    /// Next-step autoreset: the step was a reset, its outcome complete.
    Reset,
    /// The actions are held: its physics follows, then [`end_row`].
    Flying,
}

fn start_row<A: Agents>(
    env: &mut Env<A>,
    actions: &[Option<&[f32]>],
    mode: Autoreset,
    out: &mut Outcome,
) -> Result<Start, TaskError> {
    let (dim, info_dim) = (env.obs_dim(), env.info_dim());
    if mode == Autoreset::NextStep && env.core().needs_reset() {
        env.reset_row(None, &mut out.obs[..dim], &mut out.info[..info_dim])?;
        return Ok(Start::Reset);
    }
    env.begin_step_row(actions)?;
    Ok(Start::Flying)
}

/// The end of a flown step: the row written, and a same-step reset of an ended episode. Whether
/// the episode ended, and whether it was reset.
fn end_row<A: Agents>(
    env: &mut Env<A>,
    mode: Autoreset,
    out: &mut Outcome,
) -> Result<(bool, bool), TaskError> {
    let (dim, info_dim) = (env.obs_dim(), env.info_dim());
    let ending = env.end_step_row(RowOut {
        obs: &mut out.obs[..dim],
        rewards: &mut out.rewards[..A::COUNT],
        info: &mut out.info[..info_dim],
    })?;
    let reset = mode == Autoreset::SameStep && ending.ended();
    if reset {
        out.final_obs = Some(out.obs);
        // SB3 keeps the ending step's info: the reset's goes nowhere.
        let mut reset_info = [0.0; MAX_ROW_INFO];
        env.reset_row(None, &mut out.obs[..dim], &mut reset_info[..info_dim])?;
    }
    out.terminated = ending.terminated;
    out.truncated = ending.truncated;
    let ended = ending.ended();
    out.reason = ending.reason;
    Ok((ended, reset))
}

/// One sub-env's step with its plant in a world of its own, its row written to `out`.
fn step_one<A: Agents>(
    env: &mut Env<A>,
    actions: &[Option<&[f32]>],
    mode: Autoreset,
    out: &mut Outcome,
) -> Result<(), TaskError> {
    out.clear();
    if start_row(env, actions, mode, out)? == Start::Reset {
        return Ok(());
    }
    while env.core_mut().physics_due(None) {
        env.core_mut().physics_done(None);
    }
    end_row(env, mode, out)?;
    Ok(())
}

/// After sub-env `env` (slot `slot`) was reset: its new plant moved into the slot, or the slot
/// emptied when there is no episode or its plant cannot share the world. Nothing when its plant
/// is in the world already.
fn settle<A: Agents>(env: &mut Env<A>, world: &mut SharedWorld, slot: usize) {
    let core = env.core();
    if core
        .closed_loop()
        .is_some_and(|lp| lp.sim().plant().shares_world())
    {
        return;
    }
    if !env.core_mut().move_plant_into(world, Slot(slot)) {
        world.park(Slot(slot));
    }
}

/// One chunk's step, its plants in `world` (see the module documentation), its rows written to
/// `outs`; `first` is the batch index of its first sub-env.
fn step_chunk<A: Agents>(
    envs: &mut [Env<A>],
    world: &mut SharedWorld,
    acts: &[[Option<&[f32]>; MAX_AGENTS]],
    (agents, mode, first): (usize, Autoreset, usize),
    outs: &mut [Outcome],
) -> Vec<Result<(), TaskError>> {
    let n = envs.len();
    let mut results: Vec<Result<(), TaskError>> = Vec::with_capacity(n);
    let mut flying = vec![false; n];
    let mut reset_now = vec![false; n];
    for (j, (env, out)) in envs.iter_mut().zip(outs.iter_mut()).enumerate() {
        out.clear();
        let started = start_row(env, &acts[j][..agents], mode, out);
        if env.core().closed_loop().is_none() {
            world.park(Slot(j));
        }
        flying[j] = matches!(started, Ok(Start::Flying));
        // A next-step reset's plant moves in after this step's physics, which it must not see.
        reset_now[j] = matches!(started, Ok(Start::Reset));
        results.push(started.map(|_| ()).map_err(|e| in_sub_env(first + j, e)));
    }
    let mut live = flying.clone();
    loop {
        let mut any = false;
        for (env, alive) in envs.iter_mut().zip(live.iter_mut()) {
            if *alive {
                *alive = env.core_mut().physics_due(Some(world));
                any |= *alive;
            }
        }
        if !any {
            break;
        }
        world.step();
        for (env, _) in envs.iter_mut().zip(&live).filter(|(_, alive)| **alive) {
            env.core_mut().physics_done(Some(world));
        }
    }
    for (j, (env, out)) in envs.iter_mut().zip(outs.iter_mut()).enumerate() {
        if reset_now[j] {
            settle(env, world, j);
        }
        // Flying means its start succeeded.
        if !flying[j] {
            continue;
        }
        match end_row(env, mode, out) {
            Ok((_, true)) => settle(env, world, j),
            // An ended episode never steps again: its bodies leave the world.
            Ok((true, false)) => world.park(Slot(j)),
            Ok((false, false)) => {}
            Err(e) => {
                settle(env, world, j);
                results[j] = Err(in_sub_env(first + j, e));
            }
        }
    }
    results
}

fn check_len(name: &str, got: usize, want: usize) -> Result<(), TaskError> {
    if got != want {
        return Err(TaskError::invalid(
            name,
            format!("has {got} elements, expected {want}"),
        ));
    }
    Ok(())
}

/// An error of sub-environment `index`, with the index in its message.
fn in_sub_env(index: usize, e: TaskError) -> TaskError {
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

/// A batch of single-agent environments.
pub type Batch = EnvBatch<Single>;
/// A batch of team environments.
pub type TeamBatch = EnvBatch<Team>;

/// A batch of environments of agents `A` and one configuration.
pub struct EnvBatch<A: Agents> {
    envs: Vec<Env<A>>,
    /// One world per chunk of `chunk` consecutive sub-envs ([`Worlds::Shared`]; none for
    /// [`Worlds::PerEnv`]).
    worlds: Vec<SharedWorld>,
    chunk: usize,
    /// Each sub-env's row of the current step, reused from step to step.
    outcomes: Vec<Outcome>,
    autoreset: Autoreset,
    obs_dim: usize,
    agents: usize,
    info_dim: usize,
    /// Each agent's action length, in row order.
    action_dims: Vec<usize>,
    step_seconds: f64,
}

impl<A: Agents> EnvBatch<A> {
    /// `num_envs` environments of `config`; sub-env `i` draws its unseeded episode seeds from
    /// `entropy + i` until its first seeded reset. Their plants share worlds
    /// ([`Worlds::Shared`]).
    pub fn new(
        num_envs: usize,
        config: &A::Config,
        autoreset: Autoreset,
        entropy: u64,
    ) -> Result<Self, TaskError> {
        Self::with_worlds(num_envs, config, autoreset, entropy, Worlds::Shared)
    }

    /// [`EnvBatch::new`] with the plants laid out in `worlds`: shared, one world per chunk of
    /// the batch, as many chunks as the current rayon pool has threads (the layout changes the
    /// speed only, never a result), or one world per sub-env.
    pub fn with_worlds(
        num_envs: usize,
        config: &A::Config,
        autoreset: Autoreset,
        entropy: u64,
        worlds: Worlds,
    ) -> Result<Self, TaskError> {
        if num_envs == 0 {
            return Err(TaskError::invalid("num_envs", "must be at least 1"));
        }
        let envs = (0..num_envs)
            .map(|i| Env::build(config, entropy.wrapping_add(i as u64)))
            .collect::<Result<Vec<_>, _>>()?;
        let first = &envs[0];
        let (obs_dim, agents, info_dim) = (first.obs_dim(), A::COUNT, first.info_dim());
        let action_dims = first.action_dims();
        let step_seconds = first.core().step_seconds()?;
        let chunk = num_envs.div_ceil(rayon::current_num_threads().clamp(1, num_envs));
        let worlds = match worlds {
            Worlds::Shared => (0..num_envs)
                .step_by(chunk)
                .map(|start| SharedWorld::new(chunk.min(num_envs - start)))
                .collect(),
            Worlds::PerEnv => Vec::new(),
        };
        Ok(Self {
            envs,
            worlds,
            chunk,
            outcomes: (0..num_envs).map(|_| Outcome::new()).collect(),
            autoreset,
            obs_dim,
            agents,
            info_dim,
            action_dims,
            step_seconds,
        })
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Observations per row.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Agents per row.
    pub fn agents(&self) -> usize {
        self.agents
    }

    /// Info numbers per row.
    pub fn info_dim(&self) -> usize {
        self.info_dim
    }

    /// Actions per row: each agent's level's length, in row order.
    pub fn action_dim(&self) -> usize {
        self.action_dims.iter().sum()
    }

    /// Names of the info columns ([`Env::info_keys`]).
    pub fn info_keys(&self) -> Vec<String> {
        self.envs[0].info_keys()
    }

    /// Simulated seconds per step.
    pub fn step_seconds(&self) -> f64 {
        self.step_seconds
    }

    pub fn autoreset(&self) -> Autoreset {
        self.autoreset
    }

    /// Where the plants live.
    pub fn worlds(&self) -> Worlds {
        if self.worlds.is_empty() {
            Worlds::PerEnv
        } else {
            Worlds::Shared
        }
    }

    /// How many of the sub-envs' plants are in a shared world now (the others have their own).
    pub fn shared_plants(&self) -> usize {
        self.worlds.iter().map(SharedWorld::occupied).sum()
    }

    /// Sub-environment `index`.
    pub fn env(&self, index: usize) -> Result<&Env<A>, TaskError> {
        self.envs.get(index).ok_or_else(|| self.out_of_range(index))
    }

    /// Sub-environment `index`, mutably.
    pub fn env_mut(&mut self, index: usize) -> Result<&mut Env<A>, TaskError> {
        let e = self.out_of_range(index);
        self.envs.get_mut(index).ok_or(e)
    }

    fn out_of_range(&self, index: usize) -> TaskError {
        TaskError::invalid(
            "index",
            format!("{index} out of range for {} envs", self.envs.len()),
        )
    }

    /// Every sub-environment, in order.
    pub fn envs(&self) -> &[Env<A>] {
        &self.envs
    }

    /// Resets the sub-envs whose `mask` entry is true (all when `mask` is None): `Some(seed)`
    /// seeds it, `None` draws its next episode seed. Writes their rows of `obs` and `info`.
    pub fn reset(
        &mut self,
        seeds: &[Option<u64>],
        mask: Option<&[bool]>,
        obs: &mut [f32],
        info: &mut [f64],
    ) -> Result<(), TaskError> {
        let n = self.envs.len();
        let (dim, info_dim) = (self.obs_dim, self.info_dim);
        check_len("seeds", seeds.len(), n)?;
        if let Some(m) = mask {
            check_len("reset_mask", m.len(), n)?;
        }
        check_len("obs", obs.len(), n * dim)?;
        check_len("info", info.len(), n * info_dim)?;
        let reset_one = |k: usize, env: &mut Env<A>| -> Result<Option<ResetRow>, TaskError> {
            if !mask.is_none_or(|m| m[k]) {
                return Ok(None);
            }
            let mut row = ([0f32; MAX_ROW_OBS], [0f64; MAX_ROW_INFO]);
            env.reset_row(seeds[k], &mut row.0[..dim], &mut row.1[..info_dim])
                .map_err(|e| in_sub_env(k, e))?;
            Ok(Some(row))
        };
        let results: Vec<Result<Option<ResetRow>, TaskError>> = if self.worlds.is_empty() {
            self.envs
                .par_iter_mut()
                .enumerate()
                .map(|(k, env)| reset_one(k, env))
                .collect()
        } else {
            let chunk = self.chunk;
            self.envs
                .par_chunks_mut(chunk)
                .zip(self.worlds.par_iter_mut())
                .enumerate()
                .flat_map_iter(|(c, (envs, world))| {
                    let rows: Vec<_> = envs
                        .iter_mut()
                        .enumerate()
                        .map(|(j, env)| {
                            let r = reset_one(c * chunk + j, env);
                            if mask.is_none_or(|m| m[c * chunk + j]) {
                                settle(env, world, j);
                            }
                            r
                        })
                        .collect();
                    rows
                })
                .collect()
        };
        for (k, r) in results.into_iter().enumerate() {
            if let Some((o, i)) = r? {
                obs[k * dim..(k + 1) * dim].copy_from_slice(&o[..dim]);
                info[k * info_dim..(k + 1) * info_dim].copy_from_slice(&i[..info_dim]);
            }
        }
        Ok(())
    }

    /// Steps every sub-env once. `actions` (N, action_dim) in [-1, 1] (clipped); agent `j`
    /// whose `baseline[j]` is true ignores its actions and flies its baseline controller. The
    /// whole input is checked before any sub-env steps. Returns `(index, reason)` for every
    /// episode that ended.
    pub fn step(
        &mut self,
        actions: &[f32],
        baseline: &[bool],
        out: StepOutput<'_>,
    ) -> Result<Vec<(usize, String)>, TaskError> {
        let n = self.envs.len();
        let (dim, agents, info_dim) = (self.obs_dim, self.agents, self.info_dim);
        let row_actions = self.action_dim();
        check_len("actions", actions.len(), n * row_actions)?;
        check_len("baseline", baseline.len(), agents)?;
        check_len("obs", out.obs.len(), n * dim)?;
        check_len("rewards", out.rewards.len(), n * agents)?;
        check_len("terminated", out.terminated.len(), n)?;
        check_len("truncated", out.truncated.len(), n)?;
        check_len("info", out.info.len(), n * info_dim)?;
        let same_step = self.autoreset == Autoreset::SameStep;
        if same_step != out.final_obs.is_some() || same_step != out.reset.is_some() {
            return Err(TaskError::invalid(
                "final_obs",
                "same-step autoreset needs the final_obs and autoreset buffers, the others neither",
            ));
        }
        if let Some(f) = &out.final_obs {
            check_len("final_obs", f.len(), n * dim)?;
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
        let dims = &self.action_dims;
        let acts: Vec<[Option<&[f32]>; MAX_AGENTS]> = actions
            .chunks_exact(row_actions)
            .map(|row| {
                let mut a = [None; MAX_AGENTS];
                let mut at = 0;
                for (j, slot) in a.iter_mut().take(agents).enumerate() {
                    if !baseline[j] {
                        *slot = Some(&row[at..at + dims[j]]);
                    }
                    at += dims[j];
                }
                a
            })
            .collect();
        if self.autoreset == Autoreset::Disabled {
            if let Some(i) = self.envs.iter().position(|e| e.core().needs_reset()) {
                return Err(TaskError::invalid(
                    "env",
                    format!("sub-env {i}: no running episode (call reset() first)"),
                ));
            }
        }
        let mode = self.autoreset;
        let outcomes = &mut self.outcomes;
        let results: Vec<Result<(), TaskError>> = if self.worlds.is_empty() {
            self.envs
                .par_iter_mut()
                .zip(acts.par_iter())
                .zip(outcomes.par_iter_mut())
                .enumerate()
                .map(|(k, ((env, a), out))| {
                    step_one(env, &a[..agents], mode, out).map_err(|e| in_sub_env(k, e))
                })
                .collect()
        } else {
            let chunk = self.chunk;
            self.envs
                .par_chunks_mut(chunk)
                .zip(self.worlds.par_iter_mut())
                .zip(acts.par_chunks(chunk))
                .zip(outcomes.par_chunks_mut(chunk))
                .enumerate()
                .flat_map_iter(|(c, (((envs, world), a), outs))| {
                    step_chunk(envs, world, a, (agents, mode, c * chunk), outs)
                })
                .collect()
        };
        let StepOutput {
            obs,
            rewards,
            terminated,
            truncated,
            info,
            mut final_obs,
            mut reset,
        } = out;
        let mut ended = Vec::new();
        for (k, (r, o)) in results.into_iter().zip(outcomes.iter_mut()).enumerate() {
            r?;
            obs[k * dim..(k + 1) * dim].copy_from_slice(&o.obs[..dim]);
            rewards[k * agents..(k + 1) * agents].copy_from_slice(&o.rewards[..agents]);
            terminated[k] = o.terminated;
            truncated[k] = o.truncated;
            info[k * info_dim..(k + 1) * info_dim].copy_from_slice(&o.info[..info_dim]);
            if let (Some(f), Some(fo)) = (final_obs.as_deref_mut(), &o.final_obs) {
                f[k * dim..(k + 1) * dim].copy_from_slice(&fo[..dim]);
            }
            if let Some(flags) = reset.as_deref_mut() {
                flags[k] = o.final_obs.is_some();
            }
            if let Some(reason) = o.reason.take() {
                ended.push((k, reason));
            }
        }
        Ok(ended)
    }

    /// Writes every sub-env's global state
    /// ([`super::episode::EpisodeCore::write_state`]), (N, state_dim).
    pub fn states(&self, out: &mut [f32]) -> Result<(), TaskError> {
        check_len("state", out.len(), self.envs.len() * TEAM_OBS_DIM)?;
        // Sequential: a state is a copy of ground truth, far cheaper than a step.
        for (k, (row, env)) in out.chunks_mut(TEAM_OBS_DIM).zip(&self.envs).enumerate() {
            env.core().write_state(row).map_err(|e| in_sub_env(k, e))?;
        }
        Ok(())
    }

    /// Every agent's baseline action of every sub-env as `info` reports it, (N, action_dim).
    pub fn baseline_actions(&self) -> Vec<f64> {
        // One buffer for the batch: the baseline policy asks for this every step.
        let d = self.action_dim();
        let mut out = vec![0.0; self.envs.len() * d];
        for (row, env) in out.chunks_exact_mut(d).zip(&self.envs) {
            env.write_baseline_actions(row);
        }
        out
    }
}

/// Length of a global state row.
pub const STATE_DIM: usize = TEAM_OBS_DIM;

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

/// Runs `f` on a rayon pool of `threads` threads (the tests' thread-count checks).
#[cfg(test)]
pub(crate) fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rl::config::{EnvConfig, Role};
    use crate::rl::env::{TandemEnv, INFO_DIM};

    /// Episodes of 0.1 s: two steps of 50 ms.
    fn config(role: Role) -> EnvConfig {
        let mut c = EnvConfig::new(role);
        c.max_episode_seconds = Some(0.1);
        c
    }

    struct Buffers {
        obs: Vec<f32>,
        rewards: Vec<f64>,
        terminated: Vec<bool>,
        truncated: Vec<bool>,
        info: Vec<f64>,
        final_obs: Vec<f32>,
        reset: Vec<bool>,
    }

    impl Buffers {
        fn new(b: &Batch) -> Self {
            let n = b.len();
            Self {
                obs: vec![0.0; n * b.obs_dim()],
                rewards: vec![0.0; n],
                terminated: vec![false; n],
                truncated: vec![false; n],
                info: vec![0.0; n * INFO_DIM],
                final_obs: vec![0.0; n * b.obs_dim()],
                reset: vec![false; n],
            }
        }

        fn step(
            &mut self,
            b: &mut Batch,
            actions: &[f32],
        ) -> Result<Vec<(usize, String)>, TaskError> {
            let same = b.autoreset() == Autoreset::SameStep;
            b.step(
                actions,
                &[false],
                StepOutput {
                    obs: &mut self.obs,
                    rewards: &mut self.rewards,
                    terminated: &mut self.terminated,
                    truncated: &mut self.truncated,
                    info: &mut self.info,
                    final_obs: same.then_some(&mut self.final_obs[..]),
                    reset: same.then_some(&mut self.reset[..]),
                },
            )
        }
    }

    fn reset(b: &mut Batch, buf: &mut Buffers, seeds: &[Option<u64>]) {
        b.reset(seeds, None, &mut buf.obs, &mut buf.info).unwrap();
    }

    #[test]
    fn sub_env_i_equals_a_single_env_with_its_seed_whatever_the_threads() {
        let run = |threads: usize| {
            on_threads(threads, || {
                let mut b = Batch::new(3, &config(Role::Follower), Autoreset::NextStep, 0).unwrap();
                let mut buf = Buffers::new(&b);
                reset(&mut b, &mut buf, &[Some(4), Some(5), Some(6)]);
                let mut all = buf.obs.clone();
                for k in 0..5 {
                    let a: Vec<f32> = (0..6).map(|i| ((i + k) as f32 * 0.4).sin()).collect();
                    buf.step(&mut b, &a).unwrap();
                    all.extend_from_slice(&buf.obs);
                    all.extend(buf.rewards.iter().map(|r| *r as f32));
                }
                all
            })
        };
        let one = run(1);
        assert_eq!(one, run(2), "bitwise equal on 1 and 2 threads");
        // Sub-env 1 on its own, seeded 5, given the same actions.
        let mut e = TandemEnv::new(config(Role::Follower), 1).unwrap();
        let dim = e.obs_dim();
        let mut obs = vec![0.0; dim];
        e.reset(Some(5), &mut obs).unwrap();
        assert_eq!(&one[dim..2 * dim], &obs[..]);
        let row = 3 * dim + 3;
        for k in 0..2 {
            let a = [((2 + k) as f32 * 0.4).sin(), ((3 + k) as f32 * 0.4).sin()];
            let r = e.step(Some(&a), &mut obs).unwrap();
            let at = 3 * dim + k * row;
            assert_eq!(&one[at + dim..at + 2 * dim], &obs[..], "step {k}");
            assert_eq!(one[at + 3 * dim + 1], r.reward as f32);
        }
    }

    #[test]
    fn next_step_autoreset_resets_on_the_step_after_the_end() {
        let mut b = Batch::new(2, &config(Role::Leader), Autoreset::NextStep, 0).unwrap();
        let mut buf = Buffers::new(&b);
        reset(&mut b, &mut buf, &[Some(1), Some(2)]);
        let a = [0.0f32; 4];
        assert!(buf.step(&mut b, &a).unwrap().is_empty());
        let ended = buf.step(&mut b, &a).unwrap();
        assert_eq!(ended.len(), 2, "both truncate at 0.1 s: {ended:?}");
        assert!(buf.truncated.iter().all(|t| *t));
        // The next step ignores the action and starts new episodes at t = 0.
        buf.step(&mut b, &a).unwrap();
        assert!(buf.truncated.iter().chain(&buf.terminated).all(|t| !*t));
        assert_eq!(buf.rewards, vec![0.0, 0.0]);
        assert_eq!((buf.info[0], buf.info[INFO_DIM]), (0.0, 0.0));
        assert!(!b.env(0).unwrap().needs_reset());
    }

    #[test]
    fn same_step_autoreset_keeps_the_last_observation() {
        let mut b = Batch::new(1, &config(Role::Leader), Autoreset::SameStep, 0).unwrap();
        let mut buf = Buffers::new(&b);
        reset(&mut b, &mut buf, &[Some(3)]);
        let a = [0.0f32; 2];
        buf.step(&mut b, &a).unwrap();
        assert!(!buf.reset[0]);
        let ended = buf.step(&mut b, &a).unwrap();
        assert_eq!(ended[0].1, "time limit");
        assert!(buf.reset[0] && buf.truncated[0]);
        assert!(
            buf.final_obs.iter().any(|v| *v != 0.0),
            "the ended episode's"
        );
        assert!(
            buf.obs.iter().all(|v| *v == 0.0),
            "the new episode's, before any estimate"
        );
        assert!(
            (buf.info[0] - 0.1).abs() < 1e-9,
            "info is the ending step's (SB3)"
        );
    }

    #[test]
    fn bad_input_names_the_buffer_or_the_sub_env_and_steps_nothing() {
        let mut b = Batch::new(2, &config(Role::Leader), Autoreset::Disabled, 0).unwrap();
        let mut buf = Buffers::new(&b);
        let mut o = buf.obs.clone();
        let e = b
            .reset(&[Some(0)], None, &mut o, &mut buf.info)
            .unwrap_err();
        assert!(e.to_string().contains("seeds"), "{e}");
        let e = b
            .reset(&[None, None], Some(&[true]), &mut o, &mut buf.info)
            .unwrap_err();
        assert!(e.to_string().contains("reset_mask"), "{e}");
        let e = buf.step(&mut b, &[0.0; 4]).unwrap_err();
        assert!(e.to_string().contains("sub-env 0"), "{e}");
        reset(&mut b, &mut buf, &[Some(0), Some(1)]);
        let e = buf.step(&mut b, &[0.0, 0.0, 0.0, f32::NAN]).unwrap_err();
        assert!(e.is_invalid_argument());
        assert!(e.to_string().contains("action (1, 1) is nan"), "{e}");
        let e = buf.step(&mut b, &[0.0; 3]).unwrap_err();
        assert!(e.to_string().contains("actions"), "{e}");
        // Nothing moved: the next good step equals a batch that never saw the bad ones.
        buf.step(&mut b, &[0.1; 4]).unwrap();
        let mut fresh = Batch::new(2, &config(Role::Leader), Autoreset::Disabled, 0).unwrap();
        let mut fbuf = Buffers::new(&fresh);
        reset(&mut fresh, &mut fbuf, &[Some(0), Some(1)]);
        fbuf.step(&mut fresh, &[0.1; 4]).unwrap();
        assert_eq!(buf.obs, fbuf.obs);
        assert!(b.env(2).is_err());
        // An ended episode in a batch without autoreset is an error naming that sub-env.
        buf.step(&mut b, &[0.0; 4]).unwrap();
        let e = buf.step(&mut b, &[0.0; 4]).unwrap_err();
        assert!(
            e.to_string().contains("sub-env 0: no running episode"),
            "{e}"
        );
    }

    /// Random scenarios (each seed its own payload, cables, reference and disturbances) of
    /// 0.12 s, one 10 ms period a step: every episode is cut at the 12th step.
    fn random_config() -> EnvConfig {
        let mut c = EnvConfig::new(Role::Follower);
        c.scenario = crate::rl::config::RANDOM_SCENARIO.to_string();
        c.max_episode_seconds = Some(0.12);
        c.agent.action_repeat = 1;
        c
    }

    const SCRIPT_STEPS: usize = 30;

    /// What a batch of the sub-envs `ids` (sub-env `i` seeded `1000 + i`) writes over a script
    /// of steps, as bits, one list per row: resets of every third sub-env mid-episode (so that
    /// episodes end at different steps), then autoresets, actions a function of the sub-env's
    /// id and the step.
    fn script<A: Agents>(
        ids: &[usize],
        config: &A::Config,
        mode: Autoreset,
        worlds: Worlds,
        threads: usize,
    ) -> Vec<Vec<u64>> {
        on_threads(threads, || {
            let n = ids.len();
            let mut b = EnvBatch::<A>::with_worlds(n, config, mode, 99, worlds).unwrap();
            assert_eq!(b.worlds(), worlds);
            let (dim, agents, info_dim) = (b.obs_dim(), b.agents(), b.info_dim());
            let mut obs = vec![0f32; n * dim];
            let mut rewards = vec![0f64; n * agents];
            let (mut term, mut trunc) = (vec![false; n], vec![false; n]);
            let mut info = vec![0f64; n * info_dim];
            let mut final_obs = vec![0f32; n * dim];
            let mut reset = vec![false; n];
            let mut rows = vec![Vec::new(); n];
            let record = |rows: &mut Vec<Vec<u64>>, obs: &[f32], info: &[f64]| {
                for (k, row) in rows.iter_mut().enumerate() {
                    row.extend(
                        obs[k * dim..(k + 1) * dim]
                            .iter()
                            .map(|v| v.to_bits() as u64),
                    );
                    row.extend(
                        info[k * info_dim..(k + 1) * info_dim]
                            .iter()
                            .map(|v| v.to_bits()),
                    );
                }
            };
            let seeds: Vec<Option<u64>> = ids.iter().map(|i| Some(1000 + *i as u64)).collect();
            b.reset(&seeds, None, &mut obs, &mut info).unwrap();
            record(&mut rows, &obs, &info);
            let same = mode == Autoreset::SameStep;
            let mut shared_seen = 0;
            for t in 0..SCRIPT_STEPS {
                if t == 4 {
                    let mask: Vec<bool> = ids.iter().map(|i| i % 3 == 0).collect();
                    b.reset(&vec![None; n], Some(&mask), &mut obs, &mut info)
                        .unwrap();
                    record(&mut rows, &obs, &info);
                }
                let actions: Vec<f32> = ids
                    .iter()
                    .flat_map(|i| {
                        (0..agents * 2).map(move |j| (((i * 7 + t * 3 + j) as f32) * 0.37).sin())
                    })
                    .collect();
                b.step(
                    &actions,
                    &vec![false; agents],
                    StepOutput {
                        obs: &mut obs,
                        rewards: &mut rewards,
                        terminated: &mut term,
                        truncated: &mut trunc,
                        info: &mut info,
                        final_obs: same.then_some(&mut final_obs[..]),
                        reset: same.then_some(&mut reset[..]),
                    },
                )
                .unwrap();
                shared_seen = shared_seen.max(b.shared_plants());
                record(&mut rows, &obs, &info);
                for (k, row) in rows.iter_mut().enumerate() {
                    row.extend(
                        rewards[k * agents..(k + 1) * agents]
                            .iter()
                            .map(|r| r.to_bits()),
                    );
                    row.extend([term[k], trunc[k], reset[k]].map(u64::from));
                    row.extend(
                        final_obs[k * dim..(k + 1) * dim]
                            .iter()
                            .map(|v| v.to_bits() as u64),
                    );
                }
            }
            let want = if worlds == Worlds::Shared { n } else { 0 };
            assert_eq!(shared_seen, want, "plants in shared worlds");
            rows
        })
    }

    /// Sub-env `i` of a batch whose plants share worlds is the bits of sub-env `i` alone (a
    /// batch of one with a world of its own, seeded the same), whatever its neighbours' random
    /// scenarios, the thread count (so the chunks), the batch size and the autoreset mode.
    fn shared_worlds_change_no_bit<A: Agents>(config: &A::Config) {
        for mode in [Autoreset::NextStep, Autoreset::SameStep] {
            let all: Vec<usize> = (0..5).collect();
            let alone: Vec<Vec<u64>> = all
                .iter()
                .map(|&i| script::<A>(&[i], config, mode, Worlds::PerEnv, 1).remove(0))
                .collect();
            for threads in [1, 2] {
                let shared = script::<A>(&all, config, mode, Worlds::Shared, threads);
                for (i, row) in shared.iter().enumerate() {
                    assert!(*row == alone[i], "{mode:?}, {threads} threads: sub-env {i}");
                }
            }
            let per_env = script::<A>(&all, config, mode, Worlds::PerEnv, 2);
            assert!(per_env == alone, "{mode:?}: one world per sub-env");
            // Another batch size and other neighbours.
            let some = [3, 1, 4];
            let shared = script::<A>(&some, config, mode, Worlds::Shared, 2);
            for (row, &i) in shared.iter().zip(&some) {
                assert!(*row == alone[i], "{mode:?}, batch {some:?}: sub-env {i}");
            }
        }
    }

    #[test]
    fn shared_worlds_change_no_bit_of_a_single_agent_batch() {
        shared_worlds_change_no_bit::<Single>(&random_config());
    }

    #[test]
    fn shared_worlds_change_no_bit_of_a_team_batch() {
        let config = crate::rl::team::TeamConfig {
            shared: random_config(),
            ..Default::default()
        };
        shared_worlds_change_no_bit::<Team>(&config);
    }

    /// The random scenarios of the script differ in payload and cables, and episodes end at
    /// different steps: what the bitwise test above leans on.
    #[test]
    fn the_scripted_sub_envs_fly_different_systems() {
        let mut b = Batch::new(5, &random_config(), Autoreset::NextStep, 0).unwrap();
        let mut buf = Buffers::new(&b);
        let seeds: Vec<Option<u64>> = (0..5).map(|i| Some(1000 + i)).collect();
        reset(&mut b, &mut buf, &seeds);
        let payload = |b: &Batch, k: usize| {
            let p = &b
                .env(k)
                .unwrap()
                .closed_loop()
                .unwrap()
                .sim()
                .plant()
                .config()
                .payload;
            (
                p.mass.to_bits(),
                p.cable_leader.to_bits(),
                p.cable_follower.to_bits(),
            )
        };
        let systems: std::collections::BTreeSet<_> = (0..5).map(|k| payload(&b, k)).collect();
        assert_eq!(systems.len(), 5, "five different payloads and cables");
    }

    #[test]
    fn a_failure_inside_one_sub_env_names_it() {
        let e = in_sub_env(3, TaskError::UnknownScenario("x".into()));
        assert_eq!(e.to_string(), "sub-env 3: x");
        assert!(Autoreset::parse("sometimes").is_err());
        assert!(Batch::new(0, &config(Role::Leader), Autoreset::NextStep, 0).is_err());
    }
}
