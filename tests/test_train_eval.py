"""Training (a short PPO run end to end) and the evaluation against the baseline."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tandemlift import _core
from tandemlift import evaluate as ev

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
        assert abs(ev.t_quantile_975(dof) - q) < 2e-3, dof


def test_baseline_row_equals_the_baseline_run_exactly():
    episodes, rows = ev.evaluate("leader", [ev.baseline("leader")], ["S"], [0, 1])
    for e in episodes:
        direct = _core.BaselineRun("S", seed=e.seed)
        direct.advance(1e9)
        for m in ev.METRICS:
            assert e.rmse[m] == direct.metrics()["rmse"][m], (e.seed, m)
    assert rows[0]["n"] == 2 and rows[0]["policy"] == "baseline"


def test_baseline_row_equals_the_regression_reference():
    ref = json.loads((ROOT / "baselines/reference/baseline_metrics.json").read_text())["U"]
    seeds = [0, 1, 2]  # tandemlift_baselines::regression::TEST_SEEDS
    _, rows = ev.evaluate("follower", [ev.baseline("follower")], ["U"], seeds)
    for m in ["x_e", "y_e", "theta_e", "eta1", "eta2"]:
        assert rows[0][f"{m}_mean"] == pytest.approx(ref["mean"][m], rel=1e-12), m


@pytest.fixture(scope="module")
def smoke_policy(tmp_path_factory):
    out = tmp_path_factory.mktemp("policy") / "leader"
    cmd = [
        sys.executable,
        str(ROOT / "train/train_ppo.py"),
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
    for f in ["model.zip", "vecnormalize.pkl", "training.json", "curve.png"]:
        assert (smoke_policy / f).stat().st_size > 0, f
    record = json.loads((smoke_policy / "training.json").read_text())
    assert record["total_timesteps"] >= 2048 and record["seed"] == 0
    assert "train_ppo.py" in record["command"]
    policy = ev.load_trained(smoke_policy, "leader")
    episodes, rows = ev.evaluate("leader", [ev.baseline("leader"), policy], ["S"], [3])
    assert [e.policy for e in episodes] == ["baseline", "leader"]
    assert all(np.isfinite(e.rmse["x_e"]) for e in episodes)


def test_a_policy_for_the_other_role_is_refused(smoke_policy):
    with pytest.raises(ValueError, match="Leader-v0"):
        ev.load_trained(smoke_policy, "follower")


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
