//! Where a batch's plants live, and one chunk of sub-envs stepped with its plants in one world
//! (see the module documentation of [`super`]).

use super::autoreset::{end_row, start_row, Autoreset, Start};
use super::checks::in_sub_env;
use super::rows::{Outcome, MAX_AGENTS};
use crate::error::TaskError;
use crate::rl::env::{Agents, Env};
use tandemlift_env::shared_world::{SharedWorld, Slot};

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

/// One sub-env's step with its plant in a world of its own, its row written to `out`.
pub(super) fn step_one<A: Agents>(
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
pub(super) fn settle<A: Agents>(env: &mut Env<A>, world: &mut SharedWorld, slot: usize) {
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
pub(super) fn step_chunk<A: Agents>(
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
