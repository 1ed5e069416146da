"""``tandemlift.train.config``: the typed training config (unknown keys, types, defaults in one
place), and the ``[ppo]`` table it shares with the team trainer."""

from __future__ import annotations

import ast
import dataclasses
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tandemlift.train import config as C
from tandemlift.train.clone_config import CloneConfig
from tandemlift.train.hyperparameters import PPOConfig, sb3_arguments
from tandemlift.train.tables import tomllib

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = sorted((ROOT / "train/configs").glob("*.toml"))
SHIPPED = sorted((ROOT / "train/policies").glob("*/training.json"))


TRAIN_PACKAGE = ROOT / "python/tandemlift/train"


def config_class(doc: dict):
    """The config a document is of: the cloning trainer's (it has a ``[clone]`` table) or the
    PPO trainer's."""
    return CloneConfig if "clone" in doc else C.TrainConfig


MINIMAL = {"env": {"id": "TandemLift/Leader-v0"}, "ppo": {"total_timesteps": 1000}}


def with_entry(table: str, key: str, value) -> dict:
    d = {t: dict(v) for t, v in MINIMAL.items()}
    d.setdefault(table, {})[key] = value
    return d


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "cfg.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_every_shipped_config_parses(path):
    raw = tomllib.loads(path.read_text())
    cls = config_class(raw)
    cfg = cls.from_toml(path)
    recorded = cfg.to_dict()
    for table, entries in raw.items():
        for key, value in entries.items():
            assert recorded[table][key] == value, (table, key)
    assert cls.from_dict(json.loads(json.dumps(recorded))) == cfg


def test_configs_exist():
    assert {p.stem for p in CONFIGS} >= {"leader", "follower", "leader_figure8"}


@pytest.mark.parametrize("path", SHIPPED, ids=[p.parent.name for p in SHIPPED])
def test_config_recorded_by_shipped_policies_parses(path):
    config = json.loads(path.read_text())["config"]
    cfg = config_class(config).from_record(config)
    assert cfg.env.id == config["env"]["id"]


def test_unknown_key_is_an_error_naming_table_and_key(tmp_path):
    path = write(
        tmp_path, '[env]\nid = "TandemLift/Leader-v0"\n[ppo]\ntotal_timesteps = 1\ngama = 0.9\n'
    )
    with pytest.raises(ValueError, match=r"unknown key 'gama' in \[ppo\]") as e:
        C.TrainConfig.from_toml(path)
    assert str(path) in str(e.value)
    with pytest.raises(ValueError, match=r"unknown key 'n_env' in \[env\]"):
        C.TrainConfig.from_dict(with_entry("env", "n_env", 4))


def test_unknown_table_is_an_error_naming_it(tmp_path):
    with pytest.raises(ValueError, match=r"unknown table \[optim\]"):
        C.TrainConfig.from_dict({**MINIMAL, "optim": {"lr": 1e-3}})
    path = write(
        tmp_path, 'seed = 3\n[env]\nid = "TandemLift/Leader-v0"\n[ppo]\ntotal_timesteps = 1\n'
    )
    with pytest.raises(ValueError, match=r"unknown table \[seed\]"):
        C.TrainConfig.from_toml(path)


def test_a_known_table_must_be_a_table():
    with pytest.raises(ValueError, match=r"\[log\] must be a table"):
        C.TrainConfig.from_dict({**MINIMAL, "log": 5})


@pytest.mark.parametrize(
    "table,key,value",
    [
        ("ppo", "gamma", "0.99"),  # a string for a float
        ("ppo", "learning_rate", True),  # a boolean is not a number
        ("ppo", "n_steps", 256.0),  # a float for an int
        ("ppo", "n_steps", True),  # a boolean is not an int
        ("ppo", "net_arch", [64, "64"]),
        ("ppo", "net_arch", 64),
        ("ppo", "normalize_obs", 1),  # an int is not a boolean
        ("env", "team_reward", "true"),
        ("env", "id", 3),
        ("env", "action_mode", "resid"),
        ("env", "max_episode_seconds", "30"),
        ("log", "checkpoint_every", 1e5),
    ],
)
def test_a_wrong_type_is_an_error_naming_table_and_key(table, key, value):
    with pytest.raises(ValueError, match=rf"\[{table}\] {key}(\[\d+\])?: expected "):
        C.TrainConfig.from_dict(with_entry(table, key, value))


def test_ints_are_accepted_for_floats():
    cfg = C.TrainConfig.from_dict(with_entry("ppo", "gamma", 1))
    assert cfg.ppo.gamma == 1.0 and type(cfg.ppo.gamma) is float
    cfg = C.TrainConfig.from_dict(with_entry("env", "max_episode_seconds", 30))
    assert type(cfg.env.max_episode_seconds) is float


def test_missing_required_key_or_table_is_an_error():
    with pytest.raises(ValueError, match=r"missing key 'total_timesteps' in \[ppo\]"):
        C.TrainConfig.from_dict({"env": MINIMAL["env"], "ppo": {}})
    with pytest.raises(ValueError, match=r"missing key 'id' in \[env\]"):
        C.TrainConfig.from_dict({"env": {}, "ppo": MINIMAL["ppo"]})
    with pytest.raises(ValueError, match=r"missing table \[ppo\]"):
        C.TrainConfig.from_dict({"env": MINIMAL["env"]})


def test_construction_and_replace_are_checked_too():
    cfg = C.TrainConfig.from_dict(MINIMAL)
    with pytest.raises(ValueError, match=r"\[ppo\] n_steps: expected an integer"):
        dataclasses.replace(cfg.ppo, n_steps="256")
    with pytest.raises(ValueError, match=r"\[env\] n_envs"):
        C.EnvConfig(id="TandemLift/Leader-v0", n_envs=False)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.ppo.gamma = 0.5


def test_defaults_come_from_the_dataclasses():
    cfg = C.TrainConfig.from_dict(MINIMAL)
    for name, table_cls in C.TrainConfig.TABLES.items():
        table = getattr(cfg, name)
        for f in dataclasses.fields(table_cls):
            if f.default is not dataclasses.MISSING:
                assert getattr(table, f.name) == f.default, (name, f.name)
    assert cfg.log == C.LogConfig()
    assert cfg.env.n_envs == 8 and cfg.ppo.net_arch == (64, 64) and cfg.log.checkpoint_every == 0
    # every key, defaults included, is recorded
    recorded = cfg.to_dict()
    for name, table_cls in C.TrainConfig.TABLES.items():
        assert list(recorded[name]) == [f.name for f in dataclasses.fields(table_cls)]


def test_train_ppo_repeats_no_default():
    """The trainer reads the dataclasses' fields; no ``.get(key, default)`` on the config."""
    src = (TRAIN_PACKAGE / "ppo.py").read_text()
    assert not re.search(r"\.get\(\s*[\"']", src)
    assert "tomllib" not in src


def test_env_fields_are_environment_keywords_with_its_defaults():
    """Every [env] field but id and n_envs is a keyword of the environment, with its default."""
    core = pytest.importorskip("tandemlift._core")
    # The Rust core's keyword table: the only place the environments' defaults are written.
    defaults = {k["name"]: k["default"] for k in core.env_keywords()}
    env = C.EnvConfig(id="TandemLift/Leader-v0")
    for key, value in env.env_kwargs().items():
        assert key in defaults, key
        assert defaults[key] == value, key
    assert set(C.EnvConfig(id="x").env_kwargs()) | {"id", "n_envs"} == {
        f.name for f in dataclasses.fields(C.EnvConfig)
    }


@pytest.mark.parametrize("name", sorted(p.name for p in TRAIN_PACKAGE.glob("*.py")))
def test_training_modules_parse_as_python_3_10(name):
    src = (TRAIN_PACKAGE / name).read_text()
    tree = ast.parse(src, feature_version=(3, 10))
    # tomllib (3.11+) only under a version check
    for node in tree.body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
            assert "tomllib" not in names, name


def test_train_ppo_rejects_a_bad_config_before_training(tmp_path):
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("tandemlift.envs")
    path = write(tmp_path, '[env]\nid = "TandemLift/Leader-v0"\n[ppo]\ntotal_timesteps = "1"\n')
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "tandemlift.train.ppo", str(path), "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 2, done.stderr
    assert "[ppo] total_timesteps: expected an integer" in done.stderr
    assert not out.exists()


def test_reward_table_is_off_by_default_and_checked():
    cfg = C.TrainConfig.from_dict(MINIMAL)
    assert cfg.reward == C.RewardConfig() and not cfg.reward.any_term()
    on = C.TrainConfig.from_dict(with_entry("reward", "yaw_rate_weight", 2))
    assert on.reward.yaw_rate_weight == 2.0 and on.reward.any_term()
    assert C.TrainConfig.from_dict(on.to_dict()) == on
    for key, value, match in [
        # The ranges are the core's keyword domains, in their units.
        ("yaw_rate_width", 0.0, r"\[reward\] yaw_rate_width: must be in \[1e-06, 1000\] rad/s"),
        ("eta2_width", -0.1, r"\[reward\] eta2_width: must be in \[1e-06, 1000\] rad/s"),
        ("yaw_rate_weight", float("nan"), r"\[reward\] yaw_rate_weight: must be in"),
        ("yaw_rate_weight", "1", r"\[reward\] yaw_rate_weight: expected a number"),
        ("yaw_rate", 1.0, r"unknown key 'yaw_rate' in \[reward\]"),
    ]:
        with pytest.raises(ValueError, match=match):
            C.TrainConfig.from_dict(with_entry("reward", key, value))


def test_reward_terms_add_the_yaw_rate_term_from_the_ground_truth_state():
    """train_ppo's env with a yaw-rate term: the env's observations, and its rewards plus
    ``weight * exp(-(w - w_r)^2 / width^2)``, computed by the core at the step's end from the
    ground truth (the native state after the step, for a sub-env whose episode goes on) and
    reported in ``info["reward_yaw_rate"]``; the trainer adds nothing itself."""
    np = pytest.importorskip("numpy")
    pytest.importorskip("stable_baselines3")
    from tandemlift.envs._batch import native_batch
    from tandemlift.train import ppo as train_ppo

    doc = {
        "env": {"id": "TandemLift/Follower-v0", "n_envs": 2, "max_episode_seconds": 0.5},
        "ppo": {"total_timesteps": 1000, "normalize_obs": False, "normalize_reward": False},
        "reward": {"yaw_rate_weight": 2.0, "yaw_rate_width": 0.05},
    }
    shaped = train_ppo.make_env(C.TrainConfig.from_dict(doc))
    del doc["reward"]
    plain = train_ppo.make_env(C.TrainConfig.from_dict(doc))
    batch = native_batch(shaped.venv)
    keywords = batch.core.spec()["keywords"]  # the values the batch was made with
    assert {k["name"]: k["value"] for k in keywords}["reward_yaw_rate_weight"] == 2.0
    names = [c["name"] for c in leader_state_layout()]
    w, w_r = names.index("w_hat"), names.index("w_r")
    state = np.zeros((2, batch.core.state_dim), np.float32)
    np.testing.assert_array_equal(shaped.reset(), plain.reset())
    ended, bonuses = 0, []
    for _ in range(15):
        action = np.zeros((2, 2), np.float32)
        obs_s, rew_s, done_s, info_s = shaped.step(action)
        obs_p, rew_p, done_p, info_p = plain.step(action)
        np.testing.assert_array_equal(obs_s, obs_p)
        np.testing.assert_array_equal(done_s, done_p)
        bonus = batch.info[:, batch.shaping["reward_yaw_rate"]].copy()
        assert not native_batch(plain.venv).shaping
        np.testing.assert_allclose(rew_s - rew_p, bonus, rtol=1e-5, atol=1e-5)
        batch.core.states(state)
        on = ~np.asarray(done_s, bool)
        at = state.astype(np.float64)
        formula = 2.0 * np.exp(-((at[:, w] - at[:, w_r]) ** 2) / 0.05**2)
        # The state holds the reference the leader's stack sampled at its last outer update, the
        # term the one at the step's end (a period later): 6e-4 apart at this width.
        np.testing.assert_allclose(bonus[on], formula[on], atol=1e-2)
        ended += int(done_s.sum())
        bonuses.extend(bonus)
    assert ended >= 2, "no episode ended: the reset branch went untested"
    assert max(bonuses) > 1.0 and min(bonuses) < 1.0, "the term never varied"


def leader_state_layout():
    """The leader's layout, the first part of a global state row (the core's spec)."""
    from tandemlift import _core

    return _core.env_spec("leader")["agents"][0]["observation"]


def test_ppo_table_maps_onto_sb3_with_sb3s_defaults():
    """``[ppo]`` is one table for SB3 and skrl; a key a single-agent config leaves out takes
    SB3's own default, so a config that names none of the value-loss keys trains as before."""
    import inspect

    sb3 = pytest.importorskip("stable_baselines3")
    params = inspect.signature(sb3.PPO.__init__).parameters
    args = sb3_arguments(PPOConfig(total_timesteps=1))
    assert set(args) <= set(params)
    for key in ("clip_range_vf", "vf_coef", "max_grad_norm", "target_kl"):
        assert args[key] == params[key].default, key
    with pytest.raises(ValueError, match=r"\[ppo\] clip_range_vf: must be positive"):
        PPOConfig(total_timesteps=1, clip_range_vf=0.0)
