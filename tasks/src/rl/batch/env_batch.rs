//! The batch itself: its sub-envs, their worlds, and reset and step over all of them.

use super::autoreset::Autoreset;
use super::checks::{check_len, in_sub_env, non_finite_name};
use super::rows::{Outcome, ResetRow, StepOutput, MAX_AGENTS, MAX_ROW_INFO, MAX_ROW_OBS};
use super::worlds::{settle, step_chunk, step_one, Worlds};
use crate::error::TaskError;
use crate::rl::env::{Agents, Env, Single};
use crate::rl::episode::TEAM_OBS_DIM;
use crate::rl::team::Team;
use rayon::prelude::*;
use tandemlift_env::shared_world::SharedWorld;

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
