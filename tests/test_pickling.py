"""Every TandemLift env pickles (``pickle`` and cloudpickle) to a fresh env built from the same
arguments, as the cloners of SuperSuit, subprocess vector envs and Ray need; no episode state
travels."""

from __future__ import annotations

import pickle

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
from pettingzoo.utils.conversions import parallel_to_aec

from tandemlift import TandemLiftError
from tandemlift.envs import (
    TandemLiftEnv,
    TandemLiftVectorEnv,
    TeamParallelEnv,
    TeamVectorEnv,
    make_sb3_vec_env,
)

SHORT = dict(scenario="figure8", max_episode_seconds=0.5)
DUMPERS = {"pickle": pickle.dumps, "cloudpickle": cloudpickle.dumps}


def _single():
    return TandemLiftEnv("follower", action_mode="residual", gains="paper", **SHORT)


def _made():
    return gym.make("TandemLift/Leader-v0", residual_bound=0.5, **SHORT)


def _vector():
    return TandemLiftVectorEnv(3, "leader", action_repeat=2, **SHORT)


def _sb3():
    return make_sb3_vec_env("TandemLift/Follower-v0", n_envs=2, seed=7, **SHORT)


def _parallel():
    return TeamParallelEnv(leader_action_mode="replace", team_reward=True, **SHORT)


def _team_vector():
    return TeamVectorEnv(2, "same_step", follower_action_mode="replace", **SHORT)


ENVS = {
    "single": _single,
    "gym.make": _made,
    "vector": _vector,
    "sb3": _sb3,
    "parallel": _parallel,
    "team_vector": _team_vector,
}


def _reset(env, kind: str):
    """The first observation (as one array) of a seeded reset."""
    if kind == "sb3":
        return env.reset()
    if kind == "parallel":
        obs, _ = env.reset(seed=5)
        return np.concatenate([obs["leader"], obs["follower"]])
    if kind == "team_vector":
        obs, _ = env.reset(seed=5)
        return np.concatenate([obs["leader"], obs["follower"]], axis=1)
    obs, _ = env.reset(seed=5)
    return obs


def _rollout(env, kind: str, steps: int = 6) -> list[np.ndarray]:
    """Observations of a seeded reset and ``steps`` steps of fixed actions."""
    out = [_reset(env, kind)]
    for k in range(steps):
        a = np.float32(np.sin(0.3 * k))
        if kind in ("single", "gym.make"):
            obs = env.step(np.array([a, -a], np.float32))[0]
        elif kind in ("vector", "sb3"):
            obs = env.step(np.full((env.num_envs, 2), a, np.float32))[0]
        elif kind == "parallel":
            o = env.step({g: np.array([a, -a], np.float32) for g in ("leader", "follower")})[0]
            obs = np.concatenate([o["leader"], o["follower"]])
        else:
            o = env.step({g: np.full((2, 2), a, np.float32) for g in ("leader", "follower")})[0]
            obs = np.concatenate([o["leader"], o["follower"]], axis=1)
        out.append(np.asarray(obs).copy())
    return out


def _arguments(env) -> dict:
    return env.unwrapped._arguments if hasattr(env, "unwrapped") else env._arguments


def _native(env):
    return env.unwrapped.core if hasattr(env, "unwrapped") else env.core


@pytest.mark.parametrize("dumper", DUMPERS)
@pytest.mark.parametrize("kind", ENVS)
def test_an_env_round_trips_to_a_fresh_env_with_its_arguments(kind, dumper):
    env = ENVS[kind]()
    original = _rollout(env, kind)  # state the copy must not carry
    copy = pickle.loads(DUMPERS[dumper](env))
    assert type(copy) is type(env)
    assert copy is not env and _native(copy) is not _native(env)
    assert _arguments(copy) == _arguments(env)
    # A fresh env: it must be reset before it steps (the SB3 env is seeded at construction).
    if kind != "sb3":
        with pytest.raises(TandemLiftError, match="reset"):
            _step_without_reset(copy, kind)
    # Built with the same arguments, it flies the same episode from the same seed.
    again = _rollout(copy, kind)
    for k, (a, b) in enumerate(zip(original, again, strict=True)):
        assert a.tobytes() == b.tobytes(), k
    copy.close()
    env.close()


def _step_without_reset(env, kind: str) -> None:
    if kind in ("single", "gym.make"):
        env.unwrapped.step(np.zeros(2, np.float32))
    elif kind == "vector":
        env.step(np.zeros((env.num_envs, 2), np.float32))
    elif kind == "parallel":
        env.step({g: np.zeros(2, np.float32) for g in ("leader", "follower")})
    else:
        env.step({g: np.zeros((2, 2), np.float32) for g in ("leader", "follower")})


@pytest.mark.parametrize("dumper", DUMPERS)
def test_the_aec_form_of_the_team_env_round_trips(dumper):
    aec = parallel_to_aec(TeamParallelEnv(**SHORT))
    copy = pickle.loads(DUMPERS[dumper](aec))
    copy.reset(seed=1)
    aec.reset(seed=1)
    for _ in range(6):
        agent = aec.agent_selection
        assert copy.agent_selection == agent
        oa, *_ = aec.last()
        ob, *_ = copy.last()
        assert oa.tobytes() == ob.tobytes()
        aec.step(np.full(2, 0.2, np.float32))
        copy.step(np.full(2, 0.2, np.float32))


def test_a_closed_env_pickles_to_an_open_one():
    # A pickle is the recipe, not the object: closing the original does not reach the copy.
    env = _single()
    env.close()
    copy = pickle.loads(pickle.dumps(env))
    copy.reset(seed=0)
    copy.step(np.zeros(2, np.float32))
