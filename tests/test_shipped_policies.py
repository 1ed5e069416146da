"""The shipped policies (train/policies/) reproduce their evaluation tables (and the README's).

Each shipped policy carries ``evaluation/episodes.csv``, written by the command in the README:
``tandemlift evaluate --role R --policy baseline --policy train/policies/R --scenarios
noise1,noise2,noise3 --seeds 20 --out ...``. Re-running every episode would take minutes, so this
test re-runs the first seeds of each noise row and requires each episode's RMSE to match the
table within 1 % (relative). Runs are deterministic on one machine (bitwise, in our checks);
the tolerance leaves room for PyTorch's CPU kernels differing in the last bits on another
processor, which the closed loop can amplify over a 112 s flight.
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
from policy_folder import TRAINED_FILES

from tandemlift import evaluate as ev
from tandemlift import policy_files as pf

ROOT = Path(__file__).resolve().parents[1]
SEEDS = [0, 1]
REL_TOL = 0.01


def shipped(role: str) -> dict[tuple[str, str, int], dict[str, str]]:
    path = ROOT / "train/policies" / role / "evaluation/episodes.csv"
    with open(path) as f:
        return {(r["policy"], r["scenario"], int(r["seed"])): r for r in csv.DictReader(f)}


@pytest.mark.parametrize("role", ["leader", "follower"])
def test_shipped_policy_files_exist(role):
    folder = ROOT / "train/policies" / role
    for f in [*TRAINED_FILES, "evaluation/episodes.csv", "evaluation/summary.md"]:
        assert (folder / f).stat().st_size > 0, f


@pytest.mark.parametrize("role", ["leader", "follower"])
def test_shipped_policy_reproduces_its_table(role):
    table = shipped(role)
    policies = [ev.baseline(role), pf.load_trained(ROOT / "train/policies" / role, role)]
    episodes, _ = ev.evaluate(role, policies, ["noise1"], SEEDS)
    for e in episodes:
        row = table[(e.policy, e.scenario, e.seed)]
        assert (e.failure or "") == row["failure"], (e.policy, e.seed)
        for m in ev.METRICS:
            assert e.rmse[m] == pytest.approx(float(row[m]), rel=REL_TOL), (e.policy, e.seed, m)


def test_the_shipped_ctbr_follower_reproduces_its_table():
    # A follower below the payload force (action_level="ctbr", residual): its folder carries the
    # level, and its noise1 seed 0 episode matches its table.
    folder = ROOT / "train/policies/follower_ctbr"
    policy = pf.load_trained(folder, "follower")
    assert policy.env_kwargs["action_level"] == "ctbr"
    with open(folder / "evaluation/episodes.csv") as f:
        table = {(r["scenario"], int(r["seed"])): r for r in csv.DictReader(f)}
    episodes, _ = ev.evaluate("follower", [policy], ["noise1"], [0])
    row = table[("noise1", 0)]
    assert (episodes[0].failure or "") == row["failure"]
    for m in ev.METRICS:
        assert episodes[0].rmse[m] == pytest.approx(float(row[m]), rel=REL_TOL), m


def test_the_shipped_replace_follower_flies_its_whole_acceleration_command(tmp_path):
    # A follower in replace mode below the payload force (tandemlift.train.clone: behaviour cloning
    # and DAgger of the stack's own acceleration commands): its folder carries level, mode and rate,
    # and two short noise3 flights, batched as evaluate flies a policy's seeds, run to their end on
    # the reference. The baseline's own first 8 s of these seeds: x_e 0.092 and 0.047 m, y_e 0.361
    # and 0.122 m (a learned policy's transient differs from it); zero accelerations lose the
    # payload.
    folder = ROOT / "train/policies/follower_accel_replace"
    policy = pf.load_trained(folder, "follower")
    assert policy.env_kwargs["action_mode"] == "replace"
    assert policy.env_kwargs["action_level"] == "acceleration"
    assert policy.env_kwargs["action_repeat"] == 1
    short = tmp_path / "noise3_8s.toml"
    short.write_text('extends = "noise3"\n[task.episode]\nduration = 8.0\n')
    episodes, _ = ev.evaluate("follower", [policy], [str(short)], [0, 1])
    for e in episodes:
        assert e.failure is None and e.duration == pytest.approx(8.0, abs=0.02), e.seed
        assert e.rmse["x_e"] < 0.1 and e.rmse["y_e"] < 0.15, (e.seed, e.rmse)


def test_the_shipped_replace_follower_flies_a_team_seat_as_it_flies_alone(tmp_path):
    # Beside a baseline leader the team env is the single-agent env: the same episode, with the
    # follower's four numbers a step through the team batch.
    from tandemlift.episodes import run_episodes
    from tandemlift.seats import Lineup, load_seats

    short = tmp_path / "noise3_3s.toml"
    short.write_text('extends = "noise3"\n[task.episode]\nduration = 3.0\n')
    (follower,) = load_seats([str(ROOT / "train/policies/follower_accel_replace")], "follower")
    (leader,) = load_seats(["baseline"], "leader")
    (team,) = run_episodes(Lineup.pair(leader, follower), str(short), [0])
    (single,) = run_episodes(Lineup.single(follower), str(short), [0])
    assert team.failure is None and team.rmse == single.rmse


@pytest.mark.parametrize("name", ["follower_accel", "follower_accel_yaw"])
def test_the_shipped_acceleration_residual_follower_reproduces_its_table(name):
    # A residual below the payload force at level_residual_fraction 0.2 (follower_accel_yaw:
    # trained with the [reward] yaw-rate term too): its folder carries the fraction into the
    # env, and its noise1 seed 0 episode matches its table.
    folder = ROOT / "train/policies" / name
    policy = pf.load_trained(folder, "follower")
    assert policy.env_kwargs["action_level"] == "acceleration"
    assert policy.env_kwargs["level_residual_fraction"] == 0.2
    with open(folder / "evaluation/episodes.csv") as f:
        table = {(r["policy"], r["scenario"], int(r["seed"])): r for r in csv.DictReader(f)}
    episodes, _ = ev.evaluate("follower", [policy], ["noise1"], [0])
    row = table[(policy.name, "noise1", 0)]
    assert (episodes[0].failure or "") == row["failure"]
    for m in ev.METRICS:
        assert episodes[0].rmse[m] == pytest.approx(float(row[m]), rel=REL_TOL), m
