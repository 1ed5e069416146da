"""The action levels below the payload force (``action_level``): spaces, ranges and info, the
Gymnasium and PettingZoo API checks at every level, zero residuals flying the baseline, and no
communication between the agents at every level."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from tandemlift import _core
from tandemlift.envs import TeamParallelEnv, baseline_policy

LEVELS = ("payload_force", "acceleration", "ctbr", "rotor_thrusts")
LOWER = LEVELS[1:]
SHORT = dict(scenario="figure8", max_episode_seconds=0.3)
IDS = {"leader": "TandemLift/Leader-v0", "follower": "TandemLift/Follower-v0"}
#: The hummingbird's rotor limit k w_max^2 [N].
F_MAX = 8.54858e-6 * 838.0**2


@pytest.mark.parametrize("level", LEVELS)
def test_gymnasium_check_env_at_every_level(level):
    from gymnasium.utils.env_checker import check_env

    for role, env_id in IDS.items():
        env = gym.make(env_id, action_level=level, **SHORT)
        check_env(env.unwrapped, skip_render_check=True)
        dim = 2 if level == "payload_force" else 4
        assert env.action_space.shape == (dim,), role


@pytest.mark.parametrize("level", LEVELS)
def test_pettingzoo_parallel_api_at_every_level(level):
    parallel_api_test(
        TeamParallelEnv(leader_action_level=level, follower_action_level=level, **SHORT),
        num_cycles=20,
    )


def test_a_ctbr_follower_flies_beside_a_payload_force_leader():
    env = TeamParallelEnv(follower_action_level="ctbr", **SHORT)
    parallel_api_test(env, num_cycles=20)
    assert env.action_space("leader").shape == (2,)
    assert env.action_space("follower").shape == (4,)
    assert env.observation_space("follower").shape == (15 + 17,)
    assert env.metadata["render_fps"] == 100  # 5 inner periods of 2 ms per step
    obs, infos = env.reset(seed=1)
    assert infos["follower"]["baseline_action"].shape == (4,)
    # The team's default mode is residual: 0.1 of half of each replace range, and +-1 N.
    np.testing.assert_allclose(infos["leader"]["action_high"], [1.0, 1.0])
    np.testing.assert_allclose(infos["follower"]["action_high"], [0.2 * F_MAX, 0.7, 0.7, 0.2])
    assert "baseline_command" not in infos["leader"]
    for _ in range(3):
        *_, infos = env.step(
            {"leader": np.zeros(2, np.float32), "follower": np.zeros(4, np.float32)}
        )
    # The follower's own collective thrust: about its weight and half the payload's, ~9.1 N.
    assert 7.0 < infos["follower"]["baseline_command"][0] < 11.0


@pytest.mark.parametrize(
    ("level", "low", "high"),
    [
        ("acceleration", [-8.0, -8.0, -8.0, -2.0], [8.0, 8.0, 8.0, 2.0]),
        ("ctbr", [0.0, -7.0, -7.0, -2.0], [4 * F_MAX, 7.0, 7.0, 2.0]),
        ("rotor_thrusts", [0.0] * 4, [F_MAX] * 4),
    ],
)
def test_each_levels_ranges_are_in_info_in_physical_units(level, low, high):
    env = gym.make(IDS["follower"], action_level=level, **SHORT)
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["action_low"], low)
    np.testing.assert_allclose(info["action_high"], high)
    res = gym.make(IDS["follower"], action_level=level, action_mode="residual", **SHORT)
    _, info = res.reset(seed=0)
    half = 0.5 * (np.array(high) - np.array(low))
    np.testing.assert_allclose(info["action_high"], 0.1 * half)
    np.testing.assert_allclose(info["action_low"], -0.1 * half)
    names = env.unwrapped.obs_names
    assert len(names) == env.observation_space.shape[0] and names[-1] == "flight_valid"
    # Replace mode: baseline_action is baseline_command in action units (clipped into the range:
    # at the start the stack turns its heading to 0 faster than yaw_rate_bound).
    for _ in range(3):
        *_, info = env.step(np.zeros(4, np.float32))
    back = info["action_low"] + (info["baseline_action"] + 1) / 2 * (
        info["action_high"] - info["action_low"]
    )
    clipped = np.clip(info["baseline_command"], info["action_low"], info["action_high"])
    np.testing.assert_allclose(back, clipped, rtol=1e-5, atol=1e-5)
    # payload_force keeps its info keys.
    _, info = gym.make(IDS["follower"], **SHORT).reset(seed=0)
    assert "action_low" not in info and info["baseline_action"].shape == (2,)


@pytest.mark.parametrize("level", LOWER)
def test_bad_actions_get_the_errors_they_get_at_payload_force(level):
    env = gym.make(IDS["leader"], action_level=level, **SHORT)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2, np.float32))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([0.0, np.nan, 0.0, 0.0], np.float32))
    with pytest.raises(TypeError, match="floating"):
        env.step(np.zeros(4, np.int64))
    with pytest.raises(ValueError, match="action_level"):
        gym.make(IDS["leader"], action_level="attitude")
    with pytest.raises(ValueError, match="rate_bound"):
        gym.make(IDS["leader"], rate_bound=-1.0)


@pytest.mark.parametrize("level", LOWER)
def test_zero_residuals_and_the_baseline_policy_fly_the_baseline_run(level):
    kw = dict(record_trace=True, action_mode="residual", action_level=level, **SHORT)
    runs = []
    for policy in ("zeros", "baseline"):
        env = gym.make(IDS["follower"], **kw)
        env.reset(seed=4)
        act = baseline_policy(env) if policy == "baseline" else (lambda: np.zeros(4, np.float32))
        while True:
            *_, term, trunc, _ = env.step(act())
            if term or trunc:
                break
        runs.append(env.unwrapped.trace())
    run = _core.BaselineRun("figure8", seed=4)
    run.advance(0.3)
    ref = run.trace()
    for trace in runs:
        for k in ("c2_x", "c2_y", "theta"):
            assert trace[k].tobytes() == ref[k].tobytes(), (level, k)


@pytest.mark.parametrize("level", LEVELS)
def test_the_follower_does_not_hear_of_a_leader_change_in_the_step_at_any_level(level):
    # The leader gets a new reference and a very different action: the follower's observation
    # is unchanged in that step and changes later, through the payload.
    kw = dict(
        scenario="figure8",
        action_repeat=1,
        max_episode_seconds=2.0,
        leader_action_mode="replace",
        leader_action_level=level,
        follower_action_level=level,
    )
    a, b = TeamParallelEnv(**kw), TeamParallelEnv(**kw)
    a.reset(seed=2)
    b.reset(seed=2)
    dim = a.action_space("leader").shape[0]
    own = {id(a): baseline_policy(a), id(b): baseline_policy(b)}

    def step(env, leader=None):
        # The leader replaces its command by its stack's own of the last period (from info).
        act = {k: np.array(v, np.float32) for k, v in own[id(env)]().items()}
        act["follower"] = np.zeros_like(act["follower"])
        if leader is not None:
            act["leader"] = leader
        return env.step(act)[0]

    at = 30
    for _ in range(at):
        oa, ob = step(a), step(b)
    assert oa["follower"].tobytes() == ob["follower"].tobytes()
    b.schedule_leader_reference([(-6.0, 8.0)], [6.0])
    changed = np.full(dim, 0.8, np.float32)
    oa, ob = step(a), step(b, changed)
    assert oa["follower"].tobytes() == ob["follower"].tobytes()
    for _ in range(40):
        oa, ob = step(a), step(b, changed)
    assert oa["follower"].tobytes() != ob["follower"].tobytes(), "through the payload"
