"""The Gymnasium / SB3 environments on the native batch (tandemlift.envs)."""

from __future__ import annotations

import inspect
import os
import re
import subprocess
import sys
import textwrap
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import tandemlift
from tandemlift import TandemLiftError, _core, envs, render

IDS = ["TandemLift/Leader-v0", "TandemLift/Follower-v0"]
SHORT = dict(scenario="S", max_episode_seconds=1.0)


def rollout(env, seed, steps, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for k in range(steps):
        obs, *_ = env.step(actions[k])
        out.append(obs)
    return np.array(out)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_check_env(env_id):
    from gymnasium.utils.env_checker import check_env

    env = gym.make(env_id, **SHORT)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env

    check_env(gym.make(env_id, **SHORT).unwrapped, warn=True)


def test_registered_ids_and_spaces():
    for env_id in IDS:
        assert env_id in gym.registry
    lead = gym.make(IDS[0])
    fol = gym.make(IDS[1])
    assert lead.observation_space.shape == (24,)
    assert fol.observation_space.shape == (15,)
    for e in (lead, fol):
        assert e.action_space == gym.spaces.Box(-1, 1, (2,), np.float32)
        assert e.metadata["render_fps"] == 20


def test_same_seed_same_observations():
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (12, 2)).astype(np.float32)
    a = rollout(gym.make(IDS[1], **SHORT), 4, 12, acts)
    b = rollout(gym.make(IDS[1], **SHORT), 4, 12, acts)
    c = rollout(gym.make(IDS[1], **SHORT), 5, 12, acts)
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()


def test_vector_env_equals_single_envs_bitwise():
    n, steps = 3, 12
    rng = np.random.default_rng(1)
    acts = rng.uniform(-1, 1, (steps, n, 2)).astype(np.float32)
    vec = gym.make_vec(IDS[0], num_envs=n, vectorization_mode="vector_entry_point", **SHORT)
    assert isinstance(vec.unwrapped, envs.TandemLiftVectorEnv)
    v = rollout(vec, 10, steps, acts)
    for i in range(n):
        s = rollout(gym.make(IDS[0], **SHORT), 10 + i, steps, acts[:, i])
        assert v[:, i].tobytes() == s.tobytes(), i


DETERMINISM_SCRIPT = textwrap.dedent(
    """
    import numpy as np, gymnasium as gym, tandemlift, sys
    v = gym.make_vec("TandemLift/Leader-v0", num_envs=6, vectorization_mode="vector_entry_point",
                     scenario="random", max_episode_seconds=0.6)
    obs, _ = v.reset(seed=7)
    rng = np.random.default_rng(3)
    out = [obs]
    for _ in range(20):  # crosses autoresets
        obs, r, t, tr, _ = v.step(rng.uniform(-1, 1, (6, 2)).astype(np.float32))
        out += [obs, r[:, None].astype(np.float32)]
    sys.stdout.write(np.concatenate(out, axis=1).tobytes().hex())
    """
)


def test_vector_env_is_independent_of_thread_count():
    outputs = []
    for threads in ("1", "2"):
        env = {**os.environ, "RAYON_NUM_THREADS": threads}
        r = subprocess.run(
            [sys.executable, "-c", DETERMINISM_SCRIPT],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
        outputs.append(r.stdout)
    assert len(outputs[0]) > 1000
    assert outputs[0] == outputs[1]


def test_follower_observation_ignores_a_new_leader_reference():
    # Two identical episodes; in one the leader switches reference at the last outer update of
    # the next step. That step's follower observation is computed from the follower's own sensors
    # before any physics has felt the switch, so it must not change, while the ground-truth
    # tracking errors (against the leader's reference) do at once.
    kw = dict(scenario="figure8", max_episode_seconds=20.0)
    a, b = gym.make(IDS[1], **kw), gym.make(IDS[1], **kw)
    oa, _ = a.reset(seed=2)
    ob, _ = b.reset(seed=2)
    zero = np.zeros(2, np.float32)
    for _ in range(10):
        oa, *_ = a.step(zero)
        ob, *_ = b.step(zero)
    assert oa.tobytes() == ob.tobytes()
    t_last = b.unwrapped.core.render_state(0)["time"] + 0.04  # 5th period of the next step
    b.unwrapped.schedule_leader_reference([(-6.0, 8.0)], [6.0], at=t_last)
    oa, _, _, _, ia = a.step(zero)
    ob, _, _, _, ib = b.step(zero)
    assert oa.tobytes() == ob.tobytes()
    assert (ia["x_e"], ia["y_e"]) != (ib["x_e"], ib["y_e"])
    # The switch does reach the follower, through the bar, later.
    for _ in range(30):
        oa, *_ = a.step(zero)
        ob, *_ = b.step(zero)
    assert oa.tobytes() != ob.tobytes()


@pytest.mark.parametrize("gains", ["tuned", "paper"])
def test_baseline_policy_reproduces_the_baseline_run_exactly(gains):
    seconds, seed = 2.0, 3
    env = gym.make(
        IDS[0],
        scenario="figure8",
        max_episode_seconds=seconds,
        record_trace=True,
        gains=gains,
    )
    policy = envs.baseline_policy(env)
    obs, _ = env.reset(seed=seed)
    done = False
    while not done:
        action = policy(obs)
        assert action.shape == (2,) and action.dtype == np.float32
        assert env.action_space.contains(np.asarray(action))
        obs, _, term, trunc, info = env.step(action)
        done = term or trunc
    run = _core.BaselineRun("figure8", seed=seed, gains=gains)
    run.advance(seconds)
    assert env.unwrapped.metrics()["rmse"] == run.metrics()["rmse"]
    ta, tb = env.unwrapped.trace(), run.trace()
    for key in tb:
        assert ta[key].tobytes() == tb[key].tobytes(), key


def test_residual_zero_equals_baseline():
    kw = dict(scenario="figure8", max_episode_seconds=1.0, action_mode="residual")
    a, b = gym.make(IDS[1], **kw), gym.make(IDS[1], **kw)
    pa, pb = rollout(a, 1, 15, np.zeros((15, 2), np.float32)), None
    b.reset(seed=1)
    policy = envs.baseline_policy(b)
    out = [b.reset(seed=1)[0]]
    for _ in range(15):
        out.append(b.step(policy(out[-1]))[0])
    pb = np.array(out)
    assert np.array_equal(pa, pb)


def test_next_step_autoreset():
    n = 2
    vec = envs.TandemLiftVectorEnv(num_envs=n, role="leader", **SHORT)
    assert vec.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, _ = vec.reset(seed=0)
    zeros = np.zeros((n, 2), np.float32)
    ended_at = None
    for k in range(40):
        obs, rew, term, trunc, info = vec.step(zeros)
        if term.any() or trunc.any():
            ended_at = k
            ended, code = term | trunc, info["end_reason"]
            assert (code[ended] != 0).all() and (code[~ended] == 0).all()
            assert set(vec.end_messages) == set(np.flatnonzero(ended).tolist())
            break
    assert ended_at is not None
    done = term | trunc
    obs2, rew2, term2, trunc2, info2 = vec.step(zeros)
    # The reset step: reward 0, both flags false, clock back at 0 for the ended sub-envs.
    assert np.all(rew2[done] == 0.0)
    assert not term2[done].any() and not trunc2[done].any()
    assert np.all(info2["t"][done] == 0.0)
    # Its first observation is that of a fresh unseeded reset of the same stream.
    single = gym.make(IDS[0], **SHORT)
    single.reset(seed=0)
    for _ in range(ended_at + 1):
        single.step(zeros[0])
    first, _ = single.reset()
    assert first.tobytes() == obs2[0].tobytes()
    vec.close()
    assert vec.closed
    with pytest.raises(RuntimeError):
        vec.step(zeros)


def test_reset_after_reset_and_stepping_an_ended_episode():
    env = gym.make(IDS[0], **SHORT)
    o1, _ = env.reset(seed=9)
    env.step(np.zeros(2, np.float32))
    o2, info = env.reset(seed=9)
    assert o1.tobytes() == o2.tobytes() and info["t"] == 0.0
    done = False
    while not done:
        _, _, term, trunc, info = env.step(np.zeros(2, np.float32))
        done = term or trunc
    assert info["end_reason"] != 0 and isinstance(env.unwrapped.end_message, str)
    with pytest.raises(TandemLiftError, match="reset"):
        env.step(np.zeros(2, np.float32))
    env.reset()
    env.step(np.zeros(2, np.float32))
    env.close()


@pytest.mark.parametrize(
    "action, exc, fragment",
    [
        (np.zeros(3, np.float32), ValueError, "shape"),
        (np.zeros((1, 3), np.float32), ValueError, "shape"),
        (np.array([1, 0]), TypeError, "dtype"),
        (np.array(["a", "b"]), TypeError, "dtype"),
        (np.array([np.nan, 0.0], np.float32), ValueError, "finite"),
        (np.array([0.0, np.inf]), ValueError, "finite"),
    ],
)
def test_bad_actions_raise(action, exc, fragment):
    env = gym.make(IDS[0], **SHORT)
    env.reset(seed=0)
    with pytest.raises(exc, match=fragment):
        env.step(action)
    # The env is still usable.
    env.step(np.zeros(2, np.float32))


def test_bad_vector_actions_raise():
    vec = envs.TandemLiftVectorEnv(num_envs=3, role="follower", **SHORT)
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"\(3, 2\)"):
        vec.step(np.zeros((2, 2), np.float32))
    bad = np.zeros((3, 2), np.float32)
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        vec.step(bad)
    bad[2, 1] = -np.inf
    with pytest.raises(ValueError, match=r"action \(2, 1\) is -inf"):
        vec.step(bad)
    # Finite entries whose sum overflows float32 are still valid actions (clipped into the box).
    huge = np.full((3, 2), 3e38, np.float32)
    vec.step(huge)


@pytest.mark.parametrize(
    "kwargs, exc, fragment",
    [
        ({"scenario": "figure9"}, ValueError, "figure9"),
        ({"disturbance": "noise7"}, ValueError, "noise7"),
        ({"action_mode": "add"}, ValueError, "action_mode"),
        ({"gains": "fast"}, ValueError, "gains"),
        ({"action_repeat": 0}, ValueError, "action_repeat"),
        ({"max_episode_seconds": -1.0}, ValueError, "max_episode_seconds"),
        ({"render_mode": "ansi"}, ValueError, "render_mode"),
        ({"wind_speed": 3}, TypeError, "wind_speed"),
        ({"disturbance": "/nonexistent.toml"}, TandemLiftError, "nonexistent"),
    ],
)
def test_bad_keywords_raise(kwargs, exc, fragment):
    with pytest.raises(exc, match=fragment):
        gym.make(IDS[0], **kwargs)


def test_random_scenario_draws_from_the_seed():
    env = gym.make(IDS[0], scenario="random", max_episode_seconds=0.5)
    env.reset(seed=1)
    a = env.unwrapped.episode_info()
    env.reset(seed=1)
    assert env.unwrapped.episode_info() == a
    masses = set()
    for s in range(6):
        env.reset(seed=s)
        info = env.unwrapped.episode_info()
        assert 0.4 <= info["payload_mass"] <= 0.6
        assert 0.15 <= info["cable_leader"] <= 0.22
        masses.add(info["payload_mass"])
    assert len(masses) == 6


def test_privileged_observation_is_ground_truth():
    env = gym.make(IDS[0], scenario="figure8", privileged=True, max_episode_seconds=1.0)
    env.reset(seed=0)
    for _ in range(4):
        obs, _, _, _, info = env.step(np.zeros(2, np.float32))
    # Components 0-1 are the true tracking errors in the true payload frame, as info reports.
    assert obs[0] == pytest.approx(info["x_e"], abs=1e-6)
    assert obs[1] == pytest.approx(info["y_e"], abs=1e-6)
    assert obs[23] == 1.0


def test_render_returns_an_rgb_frame_and_record_video_works(tmp_path):
    env = gym.make(IDS[0], render_mode="rgb_array", **SHORT)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8
    for _ in range(3):
        env.step(np.zeros(2, np.float32))
    frame2 = env.render()
    assert not np.array_equal(frame, frame2) or frame2.std() > 0
    # Drawn things: the orange leader and the black bar appear.
    assert ((frame2 == render.LEADER).all(axis=-1)).any()
    assert ((frame2 == (20, 20, 20)).all(axis=-1)).any()
    vec = envs.TandemLiftVectorEnv(num_envs=2, role="leader", render_mode="rgb_array", **SHORT)
    vec.reset(seed=0)
    frames = vec.render()
    assert len(frames) == 2 and frames[0].shape == (400, 400, 3)
    # RecordVideo writes through moviepy (a dependency in requirements.txt).
    from gymnasium.wrappers import RecordVideo

    rec = RecordVideo(env, str(tmp_path), episode_trigger=lambda e: True)
    rec.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = rec.step(np.zeros(2, np.float32))
        done = terminated or truncated
    rec.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


def test_sb3_vec_env_same_step_reset_and_ppo_smoke():
    from stable_baselines3 import PPO

    venv = envs.make_sb3_vec_env(IDS[1], n_envs=4, seed=0, scenario="S", max_episode_seconds=0.5)
    obs = venv.reset()
    assert obs.shape == (4, 15)
    zeros = np.zeros((4, 2), np.float32)
    for _ in range(12):
        obs, rew, dones, infos = venv.step(zeros)
        if dones.any():
            break
    assert dones.any()
    for i in np.flatnonzero(dones):
        assert infos[i]["terminal_observation"].shape == (15,)
        assert "TimeLimit.truncated" in infos[i]
        # Same-step reset: the returned observation starts a new episode (all zero at t = 0).
        assert not obs[i].any()
    model = PPO("MlpPolicy", venv, n_steps=250, batch_size=250, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=2000)
    assert model.num_timesteps >= 2000
    venv.close()


def test_import_does_not_pull_in_torch():
    code = "import sys, tandemlift; print('torch' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "False"
    assert tandemlift.envs is envs


# The interface as the Rust core describes it: signatures and docstrings built from
# _core.env_keywords and _core.env_spec, obs_names, the reward terms in info, keyword
# errors raised by Rust, and the package's layout.

SECTIONS = [
    "Description",
    "Action Space",
    "Observation Space",
    "Rewards",
    "Starting State",
    "Episode End",
    "Arguments",
    "Version History",
]
TERMS = ["reward_position", "reward_heading", "reward_force", "reward_sideslip"]


def cells_of(line: str) -> list[str]:
    """The cells of a Markdown table row (``\\|`` is a ``|`` inside a cell)."""
    return [c.strip() for c in re.split(r"(?<!\\)\|", line)[1:-1]]


def env_classes():
    from tandemlift.envs.sb3 import TandemLiftSB3VecEnv

    return [envs.TandemLiftEnv, envs.TandemLiftVectorEnv, TandemLiftSB3VecEnv]


def make(kind: str, env_id: str = IDS[0], **kw):
    """A single env, a vector env or an SB3 vec env of ``env_id``."""
    if kind == "single":
        return gym.make(env_id, **kw)
    if kind == "vector":
        return gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point", **kw)
    return envs.make_sb3_vec_env(env_id, n_envs=2, **kw)


KINDS = ["single", "vector", "sb3"]


@pytest.mark.parametrize("cls", env_classes(), ids=lambda c: c.__name__)
def test_signature_spells_out_every_keyword_with_the_rust_default(cls):
    params = inspect.signature(cls.__init__).parameters
    keyword_only = [p for p in params.values() if p.kind is inspect.Parameter.KEYWORD_ONLY]
    table = _core.env_keywords()
    assert [p.name for p in keyword_only] == [k["name"] for k in table]
    for p, k in zip(keyword_only, table, strict=True):
        assert p.default == k["default"], p.name
        assert type(p.default) is type(k["default"]), p.name
    # Nothing hides behind **kwargs: an unknown keyword is Python's own TypeError.
    assert all(p.kind is not inspect.Parameter.VAR_KEYWORD for p in params.values())


@pytest.mark.parametrize("cls", env_classes(), ids=lambda c: c.__name__)
def test_docstring_has_gymnasiums_sections_and_generated_tables(cls):
    doc = inspect.getdoc(cls)
    heads = re.findall(r"^## (.+)$", doc, re.MULTILINE)
    assert heads == SECTIONS
    assert not re.search(r"^\s*\{\w+\}\s*$", doc, re.MULTILINE), "an unfilled placeholder"
    # Observation Space: one row per component of each role, in order.
    for role in ("leader", "follower"):
        layout = _core.env_spec(role)["agents"][0]["observation"]
        head = f"### {role.capitalize()} ("
        block = doc[doc.index(head) :].split("\n\n")[0].splitlines()
        cells = [cells_of(line) for line in block[1:]]
        assert cells[0] == ["Num", "Name", "Meaning", "Unit", "Scale", "Frame"]
        assert cells[2:] == [
            [str(i), f"`{c['name']}`", c["meaning"], c["unit"], c["scale"], c["frame"]]
            for i, c in enumerate(layout)
        ]
    # Arguments: every keyword with the Rust core's default and description.
    args = doc[doc.index("## Arguments") : doc.index("## Version History")]
    rows = {
        cells[0].strip("`"): cells
        for cells in (cells_of(line) for line in args.splitlines() if line.startswith("| `"))
    }
    for k in _core.env_keywords():
        assert rows[k["name"]][2] == f"`{k['default']!r}`", k["name"]
        assert rows[k["name"]][3] == k["doc"].replace("|", "\\|"), k["name"]
    assert "render_mode" in rows


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("env_id", IDS)
def test_obs_names_follow_the_observation_layout(kind, env_id):
    env = make(kind, env_id, **SHORT)
    target = env.unwrapped
    vector = kind == "vector"
    space = target.single_observation_space if vector else target.observation_space
    role = envs.ROLES[env_id]
    layout = _core.env_spec(role)["agents"][0]["observation"]
    assert target.obs_names == tuple(c["name"] for c in layout)
    assert len(target.obs_names) == space.shape[0] == (24 if role == "leader" else 15)
    env.close()


def run_random(env, steps: int, seed: int = 0):
    """(reward, info) of every step of ``env`` under random actions."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    out = []
    for _ in range(steps):
        _, reward, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        out.append((reward, info))
        if term or trunc:
            break
    return out


def test_leader_info_carries_the_reward_terms_and_the_reward_is_its_own():
    env = gym.make(IDS[0], **SHORT)
    _, info = env.reset(seed=0)
    for k in TERMS:
        assert isinstance(info[k], float), k
    steps = run_random(env, 20)
    assert len(steps) == 20
    for reward, info in steps:
        assert reward == pytest.approx(info["reward_position"] + info["reward_heading"], abs=1e-12)
    # the terms move with the state, so the check above is not vacuous
    assert len({info["reward_position"] for _, info in steps}) > 1


@pytest.mark.parametrize("team_reward", [False, True])
def test_follower_reward_from_its_terms(team_reward):
    env = gym.make(IDS[1], team_reward=team_reward, **SHORT)
    for reward, info in run_random(env, 20, seed=3):
        own = info["reward_force"] + info["reward_sideslip"]
        tracking = info["reward_position"] + info["reward_heading"]
        want = 0.5 * (own + tracking) if team_reward else own
        assert reward == pytest.approx(want, abs=1e-12)


def test_vector_infos_carry_the_reward_terms_with_masks():
    vec = envs.TandemLiftVectorEnv(num_envs=3, role="follower", team_reward=True, **SHORT)
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(5):
        _, rewards, _, _, infos = vec.step(rng.uniform(-1, 1, (3, 2)).astype(np.float32))
        for k in TERMS:
            assert infos[k].shape == (3,) and infos["_" + k].all(), k
        own = infos["reward_force"] + infos["reward_sideslip"]
        tracking = infos["reward_position"] + infos["reward_heading"]
        np.testing.assert_allclose(rewards, 0.5 * (own + tracking), rtol=0, atol=1e-12)
    # every scalar column of the core's info table is there
    for k in _core.NativeVecEnv.info_keys():
        if not k.startswith("baseline_action"):
            assert k in infos, k
    assert infos["baseline_action"].shape == (3, 2)
    assert infos["baseline_action"].flags.c_contiguous


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"privileged": "no"}, "privileged"),
        ({"team_reward": 1}, "team_reward"),
        ({"action_repeat": True}, "action_repeat"),
        ({"scenario": 3}, "scenario"),
        ({"max_episode_seconds": "30"}, "max_episode_seconds"),
    ],
)
def test_a_keyword_of_the_wrong_type_is_a_type_error_naming_it(kind, kwargs, name):
    with pytest.raises(TypeError, match=name):
        make(kind, **kwargs)


def test_gym_make_privileged_no_is_a_type_error():
    with pytest.raises(TypeError, match="privileged"):
        gym.make("TandemLift/Leader-v0", privileged="no")


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"action_mode": "add"}, "action_mode"),
        ({"gains": "fast"}, "gains"),
        ({"scenario": "figure9"}, "figure9"),
        ({"disturbance": "noise7"}, "disturbance"),
        ({"action_repeat": 0}, "action_repeat"),
        ({"max_episode_seconds": -1.0}, "max_episode_seconds"),
        ({"follower_bound": 0.0}, "follower_bound"),
    ],
)
def test_a_bad_keyword_value_is_a_value_error_and_a_tandemlift_error(kind, kwargs, name):
    with pytest.raises(ValueError, match=name) as e:
        make(kind, **kwargs)
    assert isinstance(e.value, TandemLiftError)
    assert isinstance(e.value, _core.InvalidArgumentError)


def test_roles_and_counts_are_checked():
    with pytest.raises(_core.InvalidArgumentError, match="role"):
        envs.TandemLiftEnv(role="pilot")
    with pytest.raises(ValueError, match="role"):
        envs.TandemLiftVectorEnv(num_envs=2, role="pilot")
    with pytest.raises(_core.InvalidArgumentError, match="num_envs"):
        envs.TandemLiftVectorEnv(num_envs=0)
    for bad in (True, 2.0, "2"):
        with pytest.raises(TypeError, match="num_envs"):
            envs.TandemLiftVectorEnv(num_envs=bad)
        with pytest.raises(TypeError, match="n_envs"):
            envs.make_sb3_vec_env(IDS[0], n_envs=bad)
    with pytest.raises(ValueError, match="num_envs"):
        envs.TandemLiftVectorEnv(num_envs=-1)
    with pytest.raises(ValueError, match="unknown env id"):
        envs.make_sb3_vec_env("TandemLift/Pilot-v0")


def test_keywords_reach_the_rust_core():
    # A narrower follower range changes the flight; the defaults passed explicitly do not.
    acts = np.tile(np.float32([1.0, -1.0]), (10, 1))

    def run(**kw):
        env = gym.make(IDS[1], **SHORT, **kw)
        env.reset(seed=1)
        return np.array([env.step(a)[0] for a in acts])

    defaults = {k["name"]: k["default"] for k in _core.env_keywords()}
    base = run()
    assert run(follower_bound=defaults["follower_bound"]).tobytes() == base.tobytes()
    assert run(follower_bound=0.5).tobytes() != base.tobytes()


def test_public_names_and_entry_points():
    for name in [
        "TandemLiftEnv",
        "TandemLiftVectorEnv",
        "BaselineAction",
        "baseline_policy",
        "make_sb3_vec_env",
        "ROLES",
        "register_envs",
    ]:
        assert hasattr(envs, name), name
    assert envs.ROLES == {"TandemLift/Leader-v0": "leader", "TandemLift/Follower-v0": "follower"}
    for env_id in IDS:
        spec = gym.spec(env_id)
        assert spec.entry_point == "tandemlift.envs:TandemLiftEnv"
        assert spec.vector_entry_point == "tandemlift.envs:TandemLiftVectorEnv"
    envs.register_envs()  # idempotent
    assert not hasattr(envs, "_config")
    assert isinstance(gym.make(IDS[0]).unwrapped, envs.single.TandemLiftEnv)
    from tandemlift.envs.sb3 import TandemLiftSB3VecEnv

    assert isinstance(envs.make_sb3_vec_env(IDS[0], n_envs=1), TandemLiftSB3VecEnv)
    assert tandemlift.envs is envs


IMPORT_CHECK = (
    "import tandemlift, sys; "
    "assert 'torch' not in sys.modules and 'stable_baselines3' not in sys.modules"
)


@pytest.mark.parametrize(
    "code",
    [
        IMPORT_CHECK,
        IMPORT_CHECK.replace("import tandemlift,", "import tandemlift.envs, tandemlift.evaluate,"),
    ],
)
def test_import_tandemlift_imports_neither_sb3_nor_torch(code):
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)


def test_end_reasons_come_from_the_core_and_name_their_codes():
    assert tandemlift.END_REASONS == tuple(_core.end_reasons())
    assert [r["code"] for r in tandemlift.END_REASONS] == list(range(len(tandemlift.END_REASONS)))
    assert tandemlift.end_reason(0) == "running"
    assert tandemlift.end_reason(np.int64(2)) == tandemlift.end_reason(2.0) == "time_limit"
    for bad in (-1, len(tandemlift.END_REASONS), 1.5, "crash", None):
        with pytest.raises(ValueError, match="end_reason"):
            tandemlift.end_reason(bad)


def test_a_failure_ends_with_its_code_and_the_cores_words():
    # Zero forces in `replace` mode (the single-agent default) drag c2 off its reference.
    env = gym.make(IDS[0], scenario="figure8")
    _, info = env.reset(seed=0)
    assert info["end_reason"] == 0 and env.unwrapped.end_message is None
    while True:
        _, _, term, trunc, info = env.step(np.zeros(2, np.float32))
        if term or trunc:
            break
        assert info["end_reason"] == 0 and env.unwrapped.end_message is None
    assert term and tandemlift.end_reason(info["end_reason"]) == "tracking_error"
    assert env.unwrapped.end_message.startswith("diverged: c2 is ")
    env.reset(seed=0)
    assert env.unwrapped.end_message is None, "a reset clears the last step's message"
