"""The two-agent environments (tandemlift.envs.team): PettingZoo's API, the pairing with the
single-agent envs, the native team batch, and, without a learned channel, no communication
between the agents."""

from __future__ import annotations

import inspect

import gymnasium as gym
import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

from tandemlift import TandemLiftError, _core, end_reason
from tandemlift.envs import TeamParallelEnv, TeamVectorEnv, baseline_policy
from tandemlift.envs.team import AGENTS

IDS = {"leader": "TandemLift/Leader-v0", "follower": "TandemLift/Follower-v0"}
SHORT = dict(scenario="figure8", max_episode_seconds=1.0)


def actions_at(k: int, n: int | None = None) -> dict[str, np.ndarray]:
    """Deterministic, varied actions of step ``k`` (one row, or ``n`` rows)."""
    rows = 1 if n is None else n
    base = np.arange(4 * rows, dtype=np.float32).reshape(rows, 4)
    a = np.sin(0.37 * (base + 3 * k)).astype(np.float32)
    out = {"leader": a[:, :2], "follower": a[:, 2:]}
    return {k: v[0] for k, v in out.items()} if n is None else out


def test_pettingzoo_parallel_api_and_seed_tests_pass():
    parallel_api_test(TeamParallelEnv(**SHORT), num_cycles=40)
    parallel_seed_test(lambda: TeamParallelEnv(**SHORT))


def test_spaces_are_the_single_agent_envs():
    env = TeamParallelEnv()
    assert env.possible_agents == list(AGENTS) == ["leader", "follower"]
    for agent, env_id in IDS.items():
        single = gym.make(env_id)
        assert env.observation_space(agent) == single.observation_space
        assert env.action_space(agent) == single.action_space
    assert env.state_space.shape == (39,)


def test_signature_spells_out_the_team_keywords_with_the_rust_defaults():
    params = inspect.signature(TeamVectorEnv.__init__).parameters
    team = {k["name"]: k["default"] for k in _core.env_keywords("team")}
    assert {"leader_action_mode", "follower_action_mode"} <= set(team)
    assert not {"action_mode", "privileged", "role"} & set(team)
    for name, default in team.items():
        assert params[name].default == default, name
    with pytest.raises(TypeError, match="action_mode"):
        TeamVectorEnv(1, action_mode="residual")
    with pytest.raises(ValueError, match="follower_action_mode"):
        TeamParallelEnv(follower_action_mode="add")


@pytest.mark.parametrize("mode", ["replace", "residual"])
@pytest.mark.parametrize("learned", AGENTS)
def test_a_learned_agent_with_a_baseline_partner_is_its_single_agent_env(learned, mode):
    # A policy trained alone pairs with the team env unchanged: the team with the other agent on
    # its baseline is that agent's single-agent env, bit for bit (observations and rewards).
    team = TeamParallelEnv(**{f"{learned}_action_mode": mode}, **SHORT)
    single = gym.make(IDS[learned], action_mode=mode, **SHORT)
    obs, _ = team.reset(seed=5)
    s_obs, _ = single.reset(seed=5)
    baseline = baseline_policy(team)
    for k in range(20):
        a = actions_at(k)[learned]
        act = baseline()
        act[learned] = a
        obs, rew, term, trunc, _ = team.step(act)
        s_obs, s_rew, s_term, s_trunc, _ = single.step(a)
        assert obs[learned].tobytes() == s_obs.tobytes(), k
        assert rew[learned] == s_rew
        assert (term[learned], trunc[learned]) == (s_term, s_trunc)
        if s_term or s_trunc:
            break
    assert team.agents == [], "both agents end together"


def test_both_agents_default_to_residual_where_zero_actions_fly_the_baseline():
    # What a newcomer trains first: zero (or small random) actions are the baseline's own
    # forces, so the default team flies; the single-agent envs keep `replace`.
    team = {k["name"]: k["default"] for k in _core.env_keywords("team")}
    assert team["leader_action_mode"] == team["follower_action_mode"] == "residual"
    assert {k["name"]: k["default"] for k in _core.env_keywords()}["action_mode"] == "replace"
    zero, base = TeamParallelEnv(**SHORT), TeamParallelEnv(**SHORT)
    oz, _ = zero.reset(seed=4)
    ob, _ = base.reset(seed=4)
    policy = baseline_policy(base)
    while zero.agents:
        oz, _, _, trunc, _ = zero.step({a: np.zeros(2, np.float32) for a in AGENTS})
        ob, *_ = base.step(policy())
        for a in AGENTS:
            assert oz[a].tobytes() == ob[a].tobytes()
    assert all(trunc.values()), "zero residuals fly the whole episode"


def test_the_first_observation_is_zero_until_the_stacks_first_estimate():
    # At reset no outer step has run and each UKF initialises at its first update: the honest
    # observation is zeros with `valid` = 0; the first step's observation has estimates.
    env = TeamParallelEnv(**SHORT)
    obs, _ = env.reset(seed=0)
    assert all((obs[a] == 0).all() for a in AGENTS)
    obs, *_ = env.step({a: np.zeros(2, np.float32) for a in AGENTS})
    assert all(obs[a][-1] == 1.0 for a in AGENTS), "valid after the first step"


def test_both_on_their_baseline_reproduce_the_baseline_run():
    seconds, seed = 1.5, 3
    env = TeamParallelEnv(scenario="figure8", max_episode_seconds=seconds, record_trace=True)
    policy = baseline_policy(env)
    env.reset(seed=seed)
    while env.agents:
        env.step(policy())
    run = _core.BaselineRun("figure8", seed=seed)
    run.advance(seconds)
    ta, tb = env.core.trace(0), run.trace()
    for key in tb:
        assert ta[key].tobytes() == tb[key].tobytes(), key


def test_the_vector_env_equals_parallel_envs_bitwise():
    n, seed = 3, 11
    vec = TeamVectorEnv(n, "next_step", scenario="random", max_episode_seconds=0.5)
    obs, _ = vec.reset(seed=seed)
    singles = [TeamParallelEnv(scenario="random", max_episode_seconds=0.5) for _ in range(n)]
    firsts = [e.reset(seed=seed + i)[0] for i, e in enumerate(singles)]
    for i in range(n):
        for a in AGENTS:
            assert obs[a][i].tobytes() == firsts[i][a].tobytes()
    for k in range(10):
        acts = actions_at(k, n)
        obs, rew, term, trunc, _ = vec.step(acts)
        state = vec.state()
        for i, e in enumerate(singles):
            o, r, *_ = e.step({a: acts[a][i] for a in AGENTS})
            for a in AGENTS:
                assert obs[a][i].tobytes() == o[a].tobytes(), (k, i, a)
                assert rew[a][i] == r[a]
            assert state[i].tobytes() == e.state().tobytes()
        if trunc.any():
            break
    assert trunc.all() and not term.any()


def test_the_state_is_ground_truth_in_both_layouts():
    # The state's halves are the single-agent envs' privileged observations of the same episode.
    team = TeamParallelEnv(**SHORT)
    team.reset(seed=1)
    for agent, env_id in IDS.items():
        priv = gym.make(env_id, privileged=True, **SHORT)
        priv.reset(seed=1)
        policy = baseline_policy(priv)
        for _ in range(5):
            o, *_ = priv.step(policy())
        part = o
        if agent == "leader":
            base = baseline_policy(team)
            for _ in range(5):
                team.step(base())
            state = team.state()
            assert state[:24].tobytes() == part.tobytes()
        else:
            assert state[24:].tobytes() == part.tobytes()


def test_the_follower_does_not_hear_of_a_leader_change_in_the_same_step():
    # One outer period per step: the step in which the leader gets a new reference and a very
    # different action leaves the follower's observation unchanged (its sensors measured before
    # the leader's new force acted); later the payload carries the change to it.
    kw = dict(scenario="figure8", action_repeat=1, max_episode_seconds=5.0)
    a, b = TeamParallelEnv(**kw), TeamParallelEnv(**kw)
    a.reset(seed=2)
    b.reset(seed=2)
    at = 30
    for k in range(at):
        oa, *_ = a.step(actions_at(k))
        ob, *_ = b.step(actions_at(k))
    assert oa["follower"].tobytes() == ob["follower"].tobytes()
    b.schedule_leader_reference([(-6.0, 8.0)], [6.0])
    changed = actions_at(at)
    changed["leader"] = np.array([-1.0, 1.0], np.float32)
    oa, *_ = a.step(actions_at(at))
    ob, *_ = b.step(changed)
    assert oa["follower"].tobytes() == ob["follower"].tobytes()
    assert oa["leader"].tobytes() != ob["leader"].tobytes()
    for k in range(at + 1, at + 4):
        oa, *_ = a.step(actions_at(k))
        ob, *_ = b.step({**actions_at(k), "leader": changed["leader"]})
    assert oa["follower"].tobytes() != ob["follower"].tobytes(), "through the payload"


def test_team_reward_is_shared_and_own_rewards_are_the_agents_terms():
    own = TeamParallelEnv(**SHORT)
    team = TeamParallelEnv(team_reward=True, **SHORT)
    own.reset(seed=0)
    team.reset(seed=0)
    for k in range(6):
        _, r, _, _, info = own.step(actions_at(k))
        _, rt, *_ = team.step(actions_at(k))
    i = info["leader"]
    assert r["leader"] == i["reward_position"] + i["reward_heading"]
    assert r["follower"] == i["reward_force"] + i["reward_sideslip"]
    assert rt["leader"] == rt["follower"] == pytest.approx(0.5 * (r["leader"] + r["follower"]))


def test_same_step_autoreset_keeps_the_last_observations():
    vec = TeamVectorEnv(2, "same_step", **{**SHORT, "max_episode_seconds": 0.1})
    vec.reset(seed=[4, 5])
    z = {a: np.zeros((2, 2), np.float32) for a in AGENTS}
    _, _, _, trunc, info = vec.step(z)
    assert not info["_final"].any()
    obs, _, _, trunc, info = vec.step(z)
    assert trunc.all() and info["_final"].all()
    assert [end_reason(c) for c in info["end_reason"]] == ["time_limit", "time_limit"]
    assert vec.end_messages == {0: "time limit", 1: "time limit"}
    assert all((info["final_obs"][a] != 0).any() for a in AGENTS)
    assert all((obs[a] == 0).all() for a in AGENTS), "new episodes, before any estimate"


def test_bad_input_is_a_clear_error():
    env = TeamParallelEnv(**SHORT)
    with pytest.raises(TandemLiftError, match="reset"):
        env.step(actions_at(0))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="no action for 'follower'"):
        env.step({"leader": np.zeros(2, np.float32)})
    with pytest.raises(ValueError, match="unknown agent"):
        env.step({**actions_at(0), "pilot": np.zeros(2, np.float32)})
    with pytest.raises(ValueError, match="nan"):
        env.step({**actions_at(0), "leader": np.array([np.nan, 0.0], np.float32)})
    with pytest.raises(ValueError, match="shape"):
        env.step({**actions_at(0), "leader": np.zeros(3, np.float32)})
    with pytest.raises(TypeError, match="dict"):
        env.step(np.zeros(4, np.float32))
    env.step(actions_at(0))  # nothing moved on the bad calls
    env.close()
    with pytest.raises(RuntimeError, match="closed"):
        env.reset()
