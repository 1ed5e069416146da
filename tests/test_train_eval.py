"""Training (a short PPO run end to end) and the evaluation against the baseline."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from policy_folder import TRAINED_FILES

from tandemlift import _core, intervals
from tandemlift import evaluate as ev
from tandemlift import policy_files as pf
from tandemlift.roles import ENV_IDS

ROOT = Path(__file__).resolve().parents[1]


def test_t_quantile_matches_tables():
    for dof, q in [
        (1, 12.706),
        (2, 4.303),
        (3, 3.182),
        (5, 2.571),
        (10, 2.228),
        (19, 2.093),
        (100, 1.984),
    ]:
        assert abs(intervals.t_quantile_975(dof) - q) < 2e-3, dof


def test_baseline_row_equals_the_baseline_run_exactly():
    episodes, rows = ev.evaluate("leader", [ev.baseline("leader")], ["S"], [0, 1])
    for e in episodes:
        direct = _core.BaselineRun("S", seed=e.seed)
        direct.advance(1e9)
        for m in ev.METRICS:
            assert e.rmse[m] == direct.metrics()["rmse"][m], (e.seed, m)
    assert rows[0]["n"] == 2 and rows[0]["policy"] == "baseline"


def test_baseline_row_equals_the_regression_reference():
    ref = json.loads((ROOT / "tasks/reference/baseline_metrics.json").read_text())["U"]
    seeds = [0, 1, 2]  # tandemlift_tasks::regression::TEST_SEEDS
    _, rows = ev.evaluate("follower", [ev.baseline("follower")], ["U"], seeds)
    for m in ["x_e", "y_e", "theta_e", "eta1", "eta2"]:
        assert rows[0][f"{m}_mean"] == pytest.approx(ref["mean"][m], rel=1e-12), m


@pytest.fixture(scope="module")
def smoke_policy(tmp_path_factory):
    out = tmp_path_factory.mktemp("policy") / "leader"
    cmd = [
        sys.executable,
        "-m",
        "tandemlift.train.ppo",
        str(ROOT / "train/configs/leader.toml"),
        "--total-timesteps",
        "2048",
        "--n-envs",
        "4",
        "--out",
        str(out),
        "--no-progress",
        "--tensorboard",
        str(out.parent / "tb"),
    ]
    subprocess.run(cmd, check=True, cwd=ROOT, timeout=600)
    return out


def test_short_training_leaves_a_loadable_checkpoint(smoke_policy):
    for f in TRAINED_FILES:
        assert (smoke_policy / f).stat().st_size > 0, f
    record = json.loads((smoke_policy / "training.json").read_text())
    assert record["total_timesteps"] >= 2048 and record["seed"] == 0
    assert record["command"].startswith("python -m tandemlift.train.ppo ")
    policy = pf.load_trained(smoke_policy, "leader")
    episodes, rows = ev.evaluate("leader", [ev.baseline("leader"), policy], ["S"], [3])
    assert [e.policy for e in episodes] == ["baseline", "leader"]
    assert all(np.isfinite(e.rmse["x_e"]) for e in episodes)


def test_a_trained_policy_loads_without_pickle_and_acts_as_the_sb3_files(smoke_policy):
    """tandemlift.train.ppo writes the data-only files; they give bit for bit the actions of SB3's
    pickled model.zip and vecnormalize.pkl (read by the trusted loader)."""
    record = json.loads((smoke_policy / "training.json").read_text())
    assert record["config"]["ppo"]["activation_fn"] == "tanh"
    new = pf.load_trained(smoke_policy, "leader")
    old = pf.load_pickled(smoke_policy, "leader")
    env = gym.make(ENV_IDS["leader"], **new.env_kwargs)
    act_new, act_old = new.make_act(env), old.make_act(env)
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for i in range(300):
        x = obs if i % 2 == 0 else (obs * rng.normal(scale=20.0, size=obs.shape))
        a_new, a_old = act_new(x), act_old(x)
        assert a_new.dtype == np.float32 and a_new.tobytes() == a_old.tobytes(), i
        obs, _, terminated, truncated, _ = env.step(a_new)
        if terminated or truncated:
            obs, _ = env.reset(seed=i)
    env.close()


def test_training_json_records_config_versions_and_git_commit(smoke_policy):
    from tandemlift.train.config import TrainConfig

    record = json.loads((smoke_policy / "training.json").read_text())
    versions = record["versions"]
    for k in ["python", "stable_baselines3", "torch", "gymnasium", "numpy", "tandemlift"]:
        assert isinstance(versions[k], str) and versions[k], k
    # The commit of the repository holding the config file; None only where git cannot tell.
    head = subprocess.run(
        ["git", "rev-parse", "HEAD"],
        cwd=ROOT / "train/configs",
        capture_output=True,
        text=True,
    )
    if head.returncode == 0:
        assert record["git_commit"] == head.stdout.strip()
        assert record["git_dirty"] in (True, False)
    else:
        assert record["git_commit"] is None and record["git_dirty"] is None
    # the effective config: every key, with the command line's overrides
    cfg = TrainConfig.from_dict(record["config"])
    assert cfg.ppo.total_timesteps == 2048 and cfg.env.n_envs == 4 and cfg.ppo.seed == 0
    assert record["config"]["env"]["id"] == "TandemLift/Leader-v0"


def test_a_policy_for_the_other_role_is_refused(smoke_policy):
    with pytest.raises(ValueError, match="Leader-v0"):
        pf.load_trained(smoke_policy, "follower")


def test_evaluate_cli_writes_tables_and_plots(tmp_path, smoke_policy):
    from tandemlift.cli import main

    out = tmp_path / "eval"
    code = main(
        [
            "evaluate",
            "--role",
            "leader",
            "--policy",
            "baseline",
            "--policy",
            str(smoke_policy),
            "--scenarios",
            "S",
            "--seeds",
            "2",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code == 0
    for f in [
        "episodes.csv",
        "summary.csv",
        "summary.md",
        "trajectories_S.png",
        "errors_S.png",
        "spread.png",
    ]:
        assert (out / f).stat().st_size > 0, f
    md = (out / "summary.md").read_text()
    assert "| S | baseline | 2 |" in md and "| S | leader | 2 |" in md


def test_evaluate_cli_rejects_bad_input(tmp_path, capsys):
    from tandemlift.cli import main

    assert (
        main(["evaluate", "--role", "leader", "--policy", "/nonexistent", "--out", str(tmp_path)])
        == 2
    )
    assert "no PPO model" in capsys.readouterr().err
    assert (
        main(
            [
                "evaluate",
                "--role",
                "leader",
                "--policy",
                "baseline",
                "--scenarios",
                "figure9",
                "--out",
                str(tmp_path),
            ]
        )
        == 2
    )
    assert "figure9" in capsys.readouterr().err


def test_evaluate_flies_every_env_with_the_chosen_gains(monkeypatch):
    """The gain set reaches every env: the baseline's, and a learned policy's, whose partner
    then flies those gains (a zero residual flies exactly the baseline, so both rows must
    equal the baseline run with the paper's gains)."""
    made = []
    make = gym.make

    def recording_make(env_id, **kw):
        made.append(kw)
        return make(env_id, **kw)

    monkeypatch.setattr(gym, "make", recording_make)
    zero_residual = pf.Policy(
        "zero_residual",
        {"action_mode": "residual"},
        lambda _env: lambda _obs: np.zeros(2, np.float32),
    )
    episodes, rows = ev.evaluate(
        "leader", [ev.baseline("leader"), zero_residual], ["S"], [0], gains="paper"
    )
    assert made and all(kw["gains"] == "paper" for kw in made)
    assert [e.gains for e in episodes] == ["paper", "paper"]
    assert [r["gains"] for r in rows] == ["paper", "paper"]
    direct = _core.BaselineRun("S", seed=0, gains="paper")
    direct.advance(1e9)
    for e in episodes:
        for m in ev.METRICS:
            assert e.rmse[m] == direct.metrics()["rmse"][m], (e.policy, m)
    tuned, _ = ev.evaluate("leader", [zero_residual], ["S"], [0])
    assert tuned[0].gains == "tuned" and tuned[0].rmse != episodes[1].rmse
