"""The agent spec the Rust core declares, and what reads it: the env classes' signatures and
spaces, each agent's reward terms (the shaping terms computed in the core with the episode's
own gains), the trainers' tables."""

from __future__ import annotations

import inspect
import math

import gymnasium as gym
import numpy as np
import pytest

import tandemlift  # noqa: F401  (registers the envs)
from tandemlift import _core
from tandemlift.envs import TandemLiftEnv, TandemLiftVectorEnv, baseline_policy
from tandemlift.envs.sb3 import TandemLiftSB3VecEnv
from tandemlift.envs.team import TeamParallelEnv, TeamVectorEnv

SHORT = {"max_episode_seconds": 2.0}


def keyword_parameters(cls: type) -> list[tuple[str, object]]:
    params = inspect.signature(cls.__init__).parameters.values()
    return [(p.name, p.default) for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY]


@pytest.mark.parametrize(
    ("cls", "kind"),
    [
        (TandemLiftEnv, "single"),
        (TandemLiftVectorEnv, "single"),
        (TandemLiftSB3VecEnv, "single"),
        (TeamVectorEnv, "team"),
        (TeamParallelEnv, "team"),
    ],
    ids=lambda c: getattr(c, "__name__", c),
)
def test_every_env_class_signature_is_the_cores_keyword_table(cls, kind):
    want = [(k["name"], k["default"]) for k in _core.env_keywords(kind)]
    assert keyword_parameters(cls) == want
    annotations = {
        p.name: p.annotation
        for p in inspect.signature(cls.__init__).parameters.values()
        if p.kind is inspect.Parameter.KEYWORD_ONLY
    }
    assert annotations == {k["name"]: k["type"] for k in _core.env_keywords(kind)}
    required = {"role": "leader", "n_envs": 1} if cls is TandemLiftSB3VecEnv else {}
    with pytest.raises(TypeError, match="no_such_keyword"):
        cls(**required, no_such_keyword=1)


def test_the_spec_gives_every_agent_its_layouts_in_row_order(tmp_path):
    env = TeamVectorEnv(2, follower_action_level="ctbr", **SHORT)
    specs = env.agent_specs
    assert list(specs) == list(env.possible_agents) == ["leader", "follower"]
    for name, spec in specs.items():
        assert env.observation_spaces[name].shape == (len(spec["observation"]),)
        assert env.action_spaces[name].shape == (len(spec["action"]),)
    assert specs["follower"]["action_level"] == "ctbr"
    assert [c["name"] for c in specs["follower"]["action"]] == ["thrust", "p", "q", "r"]
    obs, infos = env.reset(seed=1)
    assert infos["baseline_command"]["follower"].shape == (2, 4)
    assert "leader" not in infos["baseline_command"]
    single = gym.make("TandemLift/Follower-v0", **SHORT)
    own = single.unwrapped.agent_specs["follower"]
    assert single.unwrapped.obs_names == tuple(c["name"] for c in own["observation"])
    assert own["info"] == ["baseline_action_x", "baseline_action_y"]


@pytest.mark.parametrize("team_reward", [False, True])
def test_each_reward_is_the_sum_its_spec_declares(team_reward):
    env = TeamVectorEnv(2, team_reward=team_reward, reward_eta2_weight=0.5, **SHORT)
    act = baseline_policy(env)
    obs, infos = env.reset(seed=3)
    for _ in range(10):
        obs, rewards, term, trunc, infos = env.step(act(obs))
        for name, spec in env.agent_specs.items():
            declared = sum(p["coefficient"] * infos[p["key"]] for p in spec["reward"])
            np.testing.assert_allclose(rewards[name], declared, rtol=1e-12, atol=1e-12)
        assert infos["reward_eta2"].max() > 0.0


# The simulation gains of eq 44: the paper's (LeaderGains::simulation) and the tuned set's on
# the figure-8's payload (the gain rule leaves them as they are there).
GAINS = {"paper": (1.0, 5.0), "tuned": (3.202, 0.89)}


def eta2_terms(gains: str, steps: int = 30) -> tuple[list[float], list[dict[str, float]]]:
    """The eta2 term of the info and the privileged (true) leader observations, step by step."""
    env = gym.make(
        "TandemLift/Leader-v0",
        privileged=True,
        gains=gains,
        reward_eta2_weight=1.0,
        reward_eta2_width=0.3,
        max_episode_seconds=5.0,
    )
    names = env.unwrapped.obs_names
    act = baseline_policy(env)
    obs, _ = env.reset(seed=0)
    terms, views = [], []
    for _ in range(steps):
        obs, reward, term, trunc, info = env.step(act(obs))
        terms.append(info["reward_eta2"])
        views.append(dict(zip(names, obs.astype(np.float64), strict=True)))
        own = info["reward_position"] + info["reward_heading"]
        assert reward == pytest.approx(own + info["reward_eta2"], abs=1e-12)
    return terms, views


def bell(view: dict[str, float], k2: float, k3: float) -> float:
    w_d = view["w_r"] + view["v_r"] * k2 * view["y_e"] + k3 * view["sin_theta_e"]
    return math.exp(-((w_d - view["w_hat"]) ** 2) / 0.3**2)


@pytest.mark.parametrize("gains", ["paper", "tuned"])
def test_the_eta2_term_scores_against_the_gains_the_episode_flies(gains):
    terms, views = eta2_terms(gains)
    k2, k3 = GAINS[gains]
    other = GAINS["tuned" if gains == "paper" else "paper"]
    # The observation holds the reference the leader's stack sampled at its last outer update,
    # the term the reference at the step's end: they agree to within 1e-2 (4e-3 seen), and the
    # other gain set's law is 0.4 to 0.8 off.
    for term, view in zip(terms, views, strict=True):
        assert term == pytest.approx(bell(view, k2, k3), abs=1e-2)
    assert max(abs(t - bell(v, *other)) for t, v in zip(terms, views, strict=True)) > 0.2


def test_a_retired_reward_key_is_an_error_in_a_config_file():
    from tandemlift.train.config import TrainConfig

    doc = {
        "env": {"id": "TandemLift/Leader-v0"},
        "ppo": {"total_timesteps": 1},
        "reward": {"eta2_weight": 1.0, "eta2_k2": 3.2},
    }
    with pytest.raises(ValueError, match=r"\[reward\] eta2_k2: this key is retired"):
        TrainConfig.from_dict(doc)
    assert TrainConfig.from_record(doc).reward.eta2_weight == 1.0


def test_the_team_config_sets_each_agents_level():
    from tandemlift.train.team_config import TeamConfig

    cfg = TeamConfig.from_dict(
        {"ppo": {"total_timesteps": 1}, "env": {"follower_action_level": "acceleration"}}
    )
    assert cfg.env_kwargs()["follower_action_level"] == "acceleration"
    with pytest.raises(ValueError, match="follower_action_level"):
        TeamConfig.from_dict({"ppo": {"total_timesteps": 1}, "env": {"follower_action_level": 2}})
    with pytest.raises(ValueError, match=r"\[reward\] eta2_width: must be in"):
        TeamConfig.from_dict({"ppo": {"total_timesteps": 1}, "reward": {"eta2_width": 0.0}})
