"""``tandemlift.train.team`` (skrl MAPPO co-training; its env wrapper ``team_env``, models
``team_agent`` and export ``team_export``) and its typed config ``team_config``, whose ``[ppo]``
is the single-agent trainer's (``tandemlift.train.hyperparameters``).

The smoke run is tiny (two sub-envs, a few hundred team steps, one update): it checks the whole
path (the skrl wrapper over the native team batch, MAPPO's update, the export, the pickle-free
reload that must act bit for bit as the trained actors), not learning.
"""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from tandemlift import policy_files as pf
from tandemlift.roles import ENV_IDS
from tandemlift.train import team_config as TC
from tandemlift.train.hyperparameters import skrl_arguments
from tandemlift.train.tables import tomllib

pytest.importorskip("skrl")
pytest.importorskip("pettingzoo")

from tandemlift.train import team as T  # noqa: E402 - needs skrl
from tandemlift.train import team_agent as TA  # noqa: E402
from tandemlift.train import team_env as TE  # noqa: E402
from tandemlift.train import team_export as TX  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def tiny_skrl_env(**tables):
    """``(cfg, env)``: the skrl env of a two-sub-env config with ``tables`` added, closed on
    the way out."""
    cfg = TC.TeamConfig.from_dict(
        {"env": {"n_envs": 2}, "ppo": {"total_timesteps": 64, "n_steps": 32, "batch_size": 8}}
        | tables
    )
    env = TE.TeamSkrlEnv(cfg)
    try:
        yield cfg, env
    finally:
        env.close()


SMOKE = """
[env]
n_envs = 2
max_episode_seconds = 2.0
[ppo]
total_timesteps = 192
n_steps = 32
batch_size = 32
n_epochs = 1
seed = 3
[reward]
yaw_rate_weight = 0.1
[log]
checkpoint_every = 128
"""


def test_shipped_team_configs_parse_and_round_trip():
    paths = sorted((ROOT / "train/configs/team").glob("*.toml"))
    assert paths, "no team config"
    for path in paths:
        cfg = TC.TeamConfig.from_toml(path)
        raw = tomllib.loads(path.read_text())
        recorded = cfg.to_dict()
        for table, entries in raw.items():
            for key, value in entries.items():
                assert recorded[table][key] == value, (path, table, key)
        assert TC.TeamConfig.from_dict(json.loads(json.dumps(recorded))) == cfg


def test_config_errors_name_table_and_key(tmp_path):
    with pytest.raises(ValueError, match=r"unknown key 'lr' in \[ppo\]"):
        TC.TeamConfig.from_dict({"ppo": {"total_timesteps": 1, "lr": 1.0}})
    with pytest.raises(ValueError, match=r"unknown key 'lr' in \[mappo\]"):
        TC.TeamConfig.from_dict({"ppo": {"total_timesteps": 1}, "mappo": {"lr": 1.0}})
    with pytest.raises(ValueError, match=r"missing table \[ppo\]"):
        TC.TeamConfig.from_dict({"env": {}})
    with pytest.raises(ValueError, match=r"\[env\] leader_action_mode: expected one of"):
        TC.TeamConfig.from_dict(
            {"ppo": {"total_timesteps": 1}, "env": {"leader_action_mode": "add"}}
        )
    with pytest.raises(ValueError, match=r"batch_size: 3 does not divide"):
        TC.TeamConfig.from_dict({"ppo": {"total_timesteps": 1, "batch_size": 3}})
    with pytest.raises(ValueError, match=r"unknown table \[optim\]"):
        TC.TeamConfig.from_dict({"ppo": {"total_timesteps": 1}, "optim": {}})


def test_a_key_of_the_old_mappo_vocabulary_names_its_ppo_spelling():
    for old, new in [("rollouts", "n_steps"), ("mini_batches", "batch_size"), ("seed", "seed")]:
        with pytest.raises(ValueError, match=rf"\[mappo\] {old}: this key is \[ppo\] {new}"):
            TC.TeamConfig.from_dict({"ppo": {"total_timesteps": 1}, "mappo": {old: 1}})


def test_ppo_table_maps_onto_skrl():
    """One [ppo] table for both trainers: its values reach skrl's MAPPO under skrl's names."""
    cfg = TC.TeamConfig.from_toml(ROOT / "train/configs/team/team.toml")
    got = skrl_arguments(cfg.ppo, cfg.env.n_envs)
    assert got["rollouts"] == 256 and got["mini_batches"] == 8 and got["learning_epochs"] == 5
    assert got["ratio_clip"] == 0.2 and got["value_clip"] == 0.2 and got["value_loss_scale"] == 1.0
    assert got["kl_threshold"] == 0.0 and got["grad_norm_clip"] == 0.5
    with pytest.raises(ValueError, match=r"\[ppo\] policy"):
        skrl_arguments(TC.PPOConfig(total_timesteps=1, policy="CnnPolicy"), 2)


def test_env_keywords_are_the_team_envs_own():
    """Every [env] key but n_envs is a TeamVectorEnv keyword, with the env's default unless
    the config documents another (scenario, action modes, episode length)."""
    from tandemlift.envs import _keywords

    team = {k["name"]: k["default"] for k in _keywords.TEAM_KEYWORDS}
    own = TC.TeamEnvConfig().env_kwargs()
    overridden = {"scenario", "leader_action_mode", "follower_action_mode", "max_episode_seconds"}
    for key, value in own.items():
        assert key in team, key
        if key not in overridden:
            assert value == team[key], key


def test_smoke_run_writes_loadable_team_policies(tmp_path):
    cfg_file = tmp_path / "smoke.toml"
    cfg_file.write_text(SMOKE)
    out = tmp_path / "out"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "tandemlift.train.team",
            str(cfg_file),
            "--out",
            str(out),
            "--tensorboard",
            str(tmp_path / "runs"),
            "--no-progress",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "trained smoke: 192 team steps" in done.stdout
    for role in ("leader", "follower"):
        folder = out / role
        record = json.loads((folder / "training.json").read_text())
        assert record["role"] == role
        assert record["seed"] == 3
        assert "-m tandemlift.train.team" in record["command"]
        assert record["team_config"]["ppo"]["total_timesteps"] == 192
        assert record["team_config"]["reward"]["yaw_rate_weight"] == 0.1
        assert record["config"]["env"]["id"] == ENV_IDS[role]
        assert {"skrl", "torch", "pettingzoo", "python"} <= set(record["versions"])
        assert record["curve"] and record["curve"][-1]["timesteps"] == 192
        assert record["curve"][-1]["episodes"] >= 2  # 2 s episodes: 40 steps each
        # the pickle-free loader of tandemlift evaluate reads it as a single-agent folder
        policy = pf.load_trained(folder, role)
        assert policy.env_kwargs["action_mode"] == "residual"
        obs = np.zeros(24 if role == "leader" else 15, np.float32)
        assert policy.make_act(None)(obs).shape == (2,)
        state = torch.load(folder / "policy.pth", weights_only=True)
        assert not state["value_net.weight"].any()  # the per-agent value head is unused
    assert (out / "curve.png").stat().st_size > 0
    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == [
        "agent_128.pt",
        "agent_192.pt",
    ]
    assert list((tmp_path / "runs" / "smoke").glob("events.out.tfevents.*"))


def test_critics_see_the_state_and_actors_only_their_own_observation():
    with tiny_skrl_env() as (cfg, env):
        agent = TA.build_agent(cfg, env)
        for role, dim in (("leader", 24), ("follower", 15)):
            assert agent.policies[role].policy_net[0].in_features == dim
            assert agent.values[role].value_net_body[0].in_features == 39
            assert agent.values[role].key == "states"


def test_warm_start_copies_a_single_agent_policy_exactly():
    """[init] leader = the shipped leader: the team actor then acts bit for bit as it."""
    with tiny_skrl_env(init={"leader": str(ROOT / "train/policies/leader")}) as (cfg, env):
        agent = TA.build_agent(cfg, env)
        assert TA.warm_start(agent, cfg) == {"leader": str(ROOT / "train/policies/leader")}
        shipped = pf.load_trained(ROOT / "train/policies/leader", "leader").make_act(None)
        obs, _ = env.reset()
        rng = np.random.default_rng(1)
        rows = [obs["leader"][0].numpy(), *rng.normal(size=(8, 24)).astype(np.float32)]
        for x in rows:
            assert TX.trained_action(agent, "leader", x).tobytes() == shipped(x).tobytes()


def test_a_channel_actor_warm_started_flies_as_its_folder_whatever_the_messages():
    """With a learned channel the warm start fills the flight part: the flight action is the
    folder's policy's (to float rounding: the zero message columns join the first layer's sum),
    the message outputs start at zero, whatever the message inputs say."""
    env_table = {"n_envs": 2, "scenario": str(ROOT / "train/configs/team/tasks/noise2_link.toml")}
    init = {"leader": str(ROOT / "train/policies/team/leader")}
    with tiny_skrl_env(init=init, env={**env_table, "message_size": 2}) as (cfg, env):
        agent = TA.build_agent(cfg, env)
        TA.warm_start(agent, cfg)
        assert agent.policies["leader"].policy_net[0].in_features == 24 + 3
        shipped = pf.load_trained(ROOT / "train/policies/team/leader", "leader").make_act(None)
        rng = np.random.default_rng(2)
        for x in rng.normal(size=(8, 27)).astype(np.float32):
            a = TX.trained_action(agent, "leader", x)
            np.testing.assert_allclose(a[:2], shipped(x[:24]), atol=1e-6)
            assert a[2:].tolist() == [0.0, 0.0]


def test_warm_start_refuses_another_role():
    with tiny_skrl_env(init={"follower": str(ROOT / "train/policies/leader")}) as (cfg, env):
        with pytest.raises(ValueError, match=r"\[init\] follower: .*Leader-v0 residual policy"):
            TA.warm_start(TA.build_agent(cfg, env), cfg)


def test_critic_warmup_leaves_warm_started_actors_as_they_were(tmp_path):
    """With the actors frozen for the whole (tiny) run, the exported leader still acts bit for
    bit as the shipped single-agent leader it started from, though the critics trained."""
    cfg_file = tmp_path / "warm.toml"
    cfg_file.write_text(
        SMOKE.replace("[reward]", "[mappo]\ncritic_warmup = 1000\n[reward]")
        + f'[init]\nleader = "{ROOT / "train/policies/leader"}"\n'
    )
    args = T.argparse.Namespace(
        config=str(cfg_file),
        out=str(tmp_path / "out"),
        tensorboard=None,
        no_progress=True,
        total_timesteps=None,
        n_envs=None,
        seed=None,
    )
    cfg = T.effective_config(args)
    assert cfg.mappo.critic_warmup == 1000
    out = T.train(args, cfg)
    shipped = pf.load_trained(ROOT / "train/policies/leader", "leader").make_act(None)
    team = pf.load_trained(out / "leader", "leader").make_act(None)
    rng = np.random.default_rng(2)
    for x in rng.normal(size=(16, 24)).astype(np.float32):
        assert team(x).tobytes() == shipped(x).tobytes()
    ckpt = torch.load(out / "checkpoints/agent_192.pt", weights_only=False)  # our own file
    assert ckpt["leader"]["optimizer"]["state"], "the critic never stepped"


def test_the_skrl_env_trains_on_the_cores_reward_and_logs_the_tasks():
    """With an eta2 term the rewards skrl sees are the env's, which the core shaped (its
    ``reward_eta2`` column added to each agent's own); ``env_rewards`` is the task's reward
    without it. The trainer computes no term itself."""
    with tiny_skrl_env(reward={"eta2_weight": 2.0, "eta2_width": 0.5}) as (cfg, env):
        assert cfg.env_kwargs()["reward_eta2_weight"] == 2.0
        env.reset()
        zero = {a: torch.zeros((2, 2)) for a in ("leader", "follower")}
        seen = []
        for _ in range(5):
            _, rewards, _, _, infos = env.step(zero)
            term = np.asarray(infos["reward_eta2"], np.float64)
            assert (term > 0.0).all() and (term <= 2.0).all()
            for a in ("leader", "follower"):
                got = rewards[a].numpy().ravel().astype(np.float64)
                np.testing.assert_allclose(got, infos["env_rewards"][a] + term, rtol=1e-6)
            seen.extend(term)
        assert max(seen) - min(seen) > 1e-6, "the term never varied"


def test_export_checkpoint_writes_the_actors_the_run_ended_with(tmp_path):
    """``--export-checkpoint`` on a run's last checkpoint writes the same policy folders the run
    itself wrote: the same weights and the same normalisation, bit for bit."""
    cfg_file = tmp_path / "smoke.toml"
    cfg_file.write_text(SMOKE)
    out, exported = tmp_path / "out", tmp_path / "exported"
    tb = ["--tensorboard", str(tmp_path / "tb"), "--no-progress"]
    assert T.main([str(cfg_file), "--out", str(out), *tb]) == 0
    last = max((out / "checkpoints").glob("agent_*.pt"), key=lambda p: int(p.stem.split("_")[1]))
    args = [str(cfg_file), "--export-checkpoint", str(last), "--out", str(exported)]
    assert T.main(args) == 0
    for role in ("leader", "follower"):
        a = torch.load(out / role / "policy.pth", weights_only=True)
        b = torch.load(exported / role / "policy.pth", weights_only=True)
        assert sorted(a) == sorted(b) and all(torch.equal(a[k], b[k]) for k in a), role
        norm = "normalization.json"
        assert (out / role / norm).read_bytes() == (exported / role / norm).read_bytes(), role
