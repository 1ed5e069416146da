"""``tandemlift.train.clone``: behaviour cloning and DAgger of the stack's own commands."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from tandemlift import policy_files as pf
from tandemlift.train import clone as CL
from tandemlift.train import clone_config as CC

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
TRAIN = ROOT / "train"

TINY = """
[env]
id = "TandemLift/Follower-v0"
scenario = "figure8"
action_mode = "replace"
action_level = "acceleration"
action_repeat = 1
max_episode_seconds = 0.3
n_envs = 2

[ppo]
net_arch = [16, 16]
total_timesteps = 0
log_std_init = -3.0

[clone]
expert_steps = 120
expert_noise = 0.05
dagger_rounds = 1
dagger_steps = 60
epochs = 2
batch_size = 32
"""


def tiny_config(**clone):
    doc = tomllib.loads(TINY)
    doc["clone"].update(clone)
    return CC.CloneConfig.from_dict(doc)


def test_the_shipped_cloning_config_parses():
    cfg = CC.CloneConfig.from_toml(TRAIN / "configs/follower_accel_replace.toml")
    assert cfg.env.action_mode == "replace" and cfg.env.action_level == "acceleration"
    assert CC.CloneConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("dagger_beta", 1.5, r"\[clone\] dagger_beta: must be in \[0, 1\]"),
        ("epochs", 0, r"\[clone\] epochs: must be positive"),
        ("dagger_rounds", -1, r"\[clone\] dagger_rounds: must be >= 0"),
        ("expert_noise", -0.1, r"\[clone\] expert_noise"),
        ("epoch", 3, r"unknown key 'epoch' in \[clone\]"),
        ("batch_size", 1.5, r"\[clone\] batch_size: expected an integer"),
    ],
)
def test_a_bad_clone_entry_is_an_error_naming_it(key, value, match):
    with pytest.raises(ValueError, match=match):
        tiny_config(**{key: value})


def test_expert_mask_flies_the_stack_with_probability_beta():
    rng = np.random.default_rng(0)
    assert CL.expert_mask(rng, 5, 1.0).all()
    assert not CL.expert_mask(rng, 5, 0.0).any()
    share = np.mean([CL.expert_mask(rng, 100, 0.25).mean() for _ in range(100)])
    assert share == pytest.approx(0.25, abs=0.02)


def test_each_observation_is_labelled_with_the_stacks_command_at_it():
    # Below the payload force the observation carries the stack's own command (own_cmd_*), the
    # same number info["baseline_action"] gives for that step: a label paired with the wrong
    # step (e.g. across an autoreset) would differ from it.
    cfg = tiny_config()
    venv = CL.make_collection_env(cfg)
    try:
        collector = CL.Collector(venv, 7, np.random.default_rng(0))
        data = CL.Dataset()
        flights = collector.fly(cfg.clone.expert_steps, data)
        names = list(venv.unwrapped.obs_names) if hasattr(venv.unwrapped, "obs_names") else None
    finally:
        venv.close()
    obs, labels = data.arrays()
    assert len(data) == flights.steps == cfg.clone.expert_steps
    # 60 steps per sub-env: a 0.3 s episode of 10 ms steps (30), the autoreset's step, and 29
    # steps of the next episode, so one ended episode each.
    assert flights.record()["episodes_ended"] == 2
    assert flights.record()["failures"] == 0
    k = names.index("own_cmd_0") if names else obs.shape[1] - 5
    np.testing.assert_array_equal(obs[:, k : k + 4], labels)
    assert np.abs(labels).max() > 0.1  # real commands, not only the zeros of the resets


def test_fit_trains_the_actor_mean_and_leaves_the_critic():
    cfg = tiny_config()
    env = CL.make_env(cfg)
    try:
        from stable_baselines3 import PPO

        model = PPO("MlpPolicy", env, policy_kwargs={"net_arch": [16, 16]}, device="cpu", seed=0)
    finally:
        env.close()
    policy = model.policy
    rng = np.random.default_rng(0)
    x = rng.normal(size=(2000, policy.observation_space.shape[0])).astype(np.float32)
    w = rng.normal(scale=0.1, size=(x.shape[1], 4))
    y = np.tanh(x @ w).astype(np.float32) * 0.8
    critic = {k: v.clone() for k, v in policy.state_dict().items() if "value" in k}
    before = CL.mean_squared_error(policy, x, y)
    losses = CL.fit(policy, x, y, epochs=30, batch_size=128, learning_rate=3e-3, rng=rng)
    after = CL.mean_squared_error(policy, x, y)
    assert after < 0.1 * before and losses[-1] < losses[0]
    for k, v in policy.state_dict().items():
        if k in critic:
            assert torch.equal(v, critic[k]), k
    assert not policy.training


def test_a_tiny_cloning_run_writes_a_folder_evaluate_loads(tmp_path):
    cfg_file = tmp_path / "tiny.toml"
    cfg_file.write_text(TINY)
    out = tmp_path / "policy"
    assert CL.main([str(cfg_file), "--out", str(out)]) == 0
    record = json.loads((out / "training.json").read_text())
    phases = record["clone"]["phases"]
    assert [p["phase"] for p in phases] == ["behaviour cloning", "DAgger round 1"]
    assert [p["samples"] for p in phases] == [120, 180]
    assert record["clone"]["epochs_per_fit"] == 2 and record["ppo_timesteps"] == 0
    assert record["command"].startswith("python ") and "tiny.toml" in record["command"]
    policy = pf.load_trained(out, "follower")
    assert policy.env_kwargs == {
        "action_mode": "replace",
        "action_level": "acceleration",
        "level_residual_fraction": 0.1,
        "action_repeat": 1,
        "privileged": False,
    }
    norm = json.loads((out / "normalization.json").read_text())
    assert norm["norm_obs"] and norm["obs_rms"]["count"] == pytest.approx(120, abs=1e-3)


def test_a_fine_tune_continues_from_the_cloned_weights(tmp_path):
    # [ppo] total_timesteps > 0: PPO updates the cloned network on the same env, and the folder
    # still loads and acts as the fine-tuned network (checked inside the run).
    text = TINY.replace(
        "total_timesteps = 0", "total_timesteps = 64\nn_steps = 32\nbatch_size = 32"
    )
    cfg_file = tmp_path / "tune.toml"
    cfg_file.write_text(text.replace("dagger_rounds = 1", "dagger_rounds = 0"))
    out = tmp_path / "policy"
    assert CL.main([str(cfg_file), "--out", str(out)]) == 0
    record = json.loads((out / "training.json").read_text())
    assert record["ppo_timesteps"] == 64
    assert record["total_timesteps"] == 120 + 64
    pf.load_trained(out, "follower")
    # The same run without the fine-tune (a deterministic clone) ends with other actor weights.
    (tmp_path / "clone.toml").write_text(cfg_file.read_text().replace("= 64", "= 0"))
    assert CL.main([str(tmp_path / "clone.toml"), "--out", str(tmp_path / "clone")]) == 0
    tuned, cloned = (torch.load(d / "policy.pth") for d in (out, tmp_path / "clone"))
    assert not torch.equal(tuned["action_net.weight"], cloned["action_net.weight"])
