"""``tandemlift.train.sweep``: its parsing and config checks, and a two-trial Ray Tune sweep on a
local Ray started here that is interrupted (SIGINT) after its first trial, resumed by the same
command, and finished without training the first trial again."""

from __future__ import annotations

import argparse
import csv
import json
import queue
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from line_pump import line_queue

ray = pytest.importorskip("ray")

from tandemlift.train import sweep  # noqa: E402 - needs ray

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ["-m", "tandemlift.train.sweep"]
pytestmark = pytest.mark.timeout(900)


def test_grid_values_are_toml_values():
    assert sweep.parse_values("1e-4,3e-4") == [1e-4, 3e-4]
    assert sweep.parse_values("[64,64],[128,128]") == [[64, 64], [128, 128]]
    assert sweep.parse_values('"random",figure8') == ["random", "figure8"]
    assert sweep.key_values("ppo.learning_rate=1e-4,3e-4", True) == (
        "ppo.learning_rate",
        [1e-4, 3e-4],
    )
    assert sweep.key_values("env.privileged=true", False) == ("env.privileged", True)
    with pytest.raises(argparse.ArgumentTypeError, match="TABLE.KEY=VALUE"):
        sweep.key_values("learning_rate=1e-4", True)
    assert sweep.points({"a.x": [1, 2], "b.y": ["p", "q"]}) == [
        {"a.x": 1, "b.y": "p"},
        {"a.x": 1, "b.y": "q"},
        {"a.x": 2, "b.y": "p"},
        {"a.x": 2, "b.y": "q"},
    ]
    assert sweep.points({}) == [{}]


def test_a_trial_config_is_the_file_with_the_overrides_and_round_trips_through_toml():
    tomllib = sweep.tomllib  # tomli on Python 3.10
    doc = tomllib.loads((ROOT / "train/configs/leader.toml").read_text())
    trial = sweep.with_overrides(doc, {"ppo.learning_rate": 1e-4, "env.n_envs": 2})
    assert trial["ppo"]["learning_rate"] == 1e-4 and trial["env"]["n_envs"] == 2
    assert doc["ppo"].get("learning_rate") != 1e-4  # the file's own stays as it was
    assert tomllib.loads(sweep.toml_text(trial)) == trial
    sweep.check_config("tandemlift.train.ppo", trial)
    with pytest.raises(ValueError, match="learning_rat"):
        sweep.check_config(
            "tandemlift.train.ppo", sweep.with_overrides(doc, {"ppo.learning_rat": 1.0})
        )


def test_a_bad_grid_key_stops_the_sweep_before_ray_starts(tmp_path):
    cmd = [sys.executable, *SWEEP, str(ROOT / "train/configs/leader.toml"), "--seeds", "2"]
    cmd += ["--grid", "ppo.gama=0.9,0.99", "--out", str(tmp_path / "sw")]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert "unknown key 'gama' in [ppo]" in done.stderr
    assert not (tmp_path / "sw").exists()


@pytest.fixture(scope="module")
def ray_address():
    """A private two-CPU Ray started here; the sweeps connect to it as drivers of their own."""
    ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level="warning")
    try:
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()


def _wait_for(q: queue.Queue, text: str, timeout: float) -> list[str]:
    seen, end = [], time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            line = q.get(timeout=max(end - time.monotonic(), 0.01))
        except queue.Empty:
            break
        if line is None:
            break
        seen.append(line)
        if text in line:
            return seen
    raise AssertionError(f"no {text!r} within {timeout} s:\n{''.join(seen[-40:])}")


def _summary(out: Path) -> dict[str, dict[str, str]]:
    """summary.csv's rows by their budget (the grid's one key)."""
    with open(out / "summary.csv") as f:
        return {row["ppo.total_timesteps"]: row for row in csv.DictReader(f)}


def test_a_two_trial_sweep_is_interrupted_resumes_and_finishes(ray_address, tmp_path):
    out = tmp_path / "sweep"
    # Two trials one after the other: a short one, then a longer one that the SIGINT interrupts.
    cmd = [sys.executable, *SWEEP, str(ROOT / "train/configs/leader.toml"), "--seeds", "1"]
    cmd += ["--grid", "ppo.total_timesteps=1024,12000", "--set", "env.n_envs=2"]
    cmd += ["--max-concurrent", "1", "--eval-scenarios", "S", "--eval-seeds", "1"]
    cmd += ["--out", str(out), "--ray", ray_address]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    try:
        q = line_queue(proc.stdout)
        seen = _wait_for(q, "sweep: started trial_00001", timeout=300)
        time.sleep(2)
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code == 130, "".join(seen[-30:])
    rows = _summary(out)
    assert rows["1024"]["status"] == "done" and rows["12000"]["status"] == "unfinished", rows
    first = next(out.glob("trial_00000_seed0_*/checkpoint_000000/training.json"))
    trained_once = first.read_bytes()

    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert "sweep: resuming" in done.stdout
    assert "started trial_00000" not in done.stdout  # the finished trial is not run again
    assert first.read_bytes() == trained_once
    rows = _summary(out)
    assert [rows[n]["status"] for n in ("1024", "12000")] == ["done", "done"]
    for n in ("1024", "12000"):
        assert float(rows[n]["eval_x_e"]) > 0 and int(rows[n]["timesteps"]) >= int(n)
        assert Path(rows[n]["checkpoint"], "policy.pth").is_file()
        assert Path(rows[n]["checkpoint"], "evaluation", "summary.md").is_file()
    record = json.loads((out / "sweep.json").read_text())
    assert record["seeds"] == [0] and record["overrides"] == {"env.n_envs": 2}
    assert "| 0 | 12000 | done |" in (out / "summary.md").read_text()

    other = [*cmd[: cmd.index("--seeds") + 1], "3", *cmd[cmd.index("--seeds") + 2 :]]
    refused = subprocess.run(other, cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert refused.returncode == 2 and "holds another sweep" in refused.stderr


def test_the_team_trainer_sweeps_and_its_pair_is_evaluated_together(ray_address, tmp_path):
    pytest.importorskip("skrl")
    pytest.importorskip("pettingzoo")
    out = tmp_path / "team"
    cmd = [sys.executable, *SWEEP, str(ROOT / "train/configs/team/team.toml")]
    cmd += ["--trainer", "team", "--seeds", "1", "--set", "ppo.total_timesteps=256"]
    cmd += ["--set", "env.n_envs=2", "--set", "ppo.n_steps=64", "--set", "ppo.batch_size=64"]
    cmd += ["--eval-scenarios", "S"]
    cmd += ["--eval-seeds", "1", "--out", str(out), "--ray", ray_address]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    with open(out / "summary.csv") as f:
        (row,) = list(csv.DictReader(f))
    assert row["status"] == "done" and float(row["eval_x_e"]) > 0
    checkpoint = Path(row["checkpoint"])
    for role in ("leader", "follower"):
        assert (checkpoint / role / "policy.pth").is_file()
        assert int(row[f"{role}/timesteps"]) >= 256
    assert "| S | leader + follower | 1 |" in (checkpoint / "evaluation/summary.md").read_text()
