"""The shipped team policies (train/policies/team/) load pickle-free and reproduce their table.

``train/policies/team/evaluation/episodes.csv`` is written by ``python -m
tandemlift.train.evaluate_team --out train/policies/team/evaluation --heldout`` (20 seeds; the
command is in the team README). Re-running it all takes minutes, so this test re-runs the first
seeds of noise1 for the baseline pair and the co-trained pair and requires each episode's RMSE to
match the table within 1 %
(relative), as tests/test_shipped_policies.py does for the single-agent policies. A further
check ties the team env's evaluation to the single-agent one: the shipped single-agent leader
with the baseline follower, flown in the team env, reproduces the leader's own table.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from tandemlift import evaluate as ev
from tandemlift import policy_files as pf
from tandemlift.seats import load_pair

pytest.importorskip("pettingzoo")

ROOT = Path(__file__).resolve().parents[1]
TEAM = ROOT / "train/policies/team"
SEEDS = [0, 1]
REL_TOL = 0.01


def evaluate_team():
    from tandemlift.train import evaluate_team

    return evaluate_team


def table(path: Path) -> dict[tuple[str, str, int], dict[str, str]]:
    with open(path) as f:
        return {(r["policy"], r["scenario"], int(r["seed"])): r for r in csv.DictReader(f)}


def assert_matches(episodes, rows, name=None):
    for e in episodes:
        row = rows[(name or e.policy, e.scenario, e.seed)]
        assert (e.failure or "") == row["failure"], (e.policy, e.scenario, e.seed)
        for m in ev.METRICS:
            assert e.rmse[m] == pytest.approx(float(row[m]), rel=REL_TOL), (e.policy, e.seed, m)


def test_team_policy_files_exist():
    for f in [
        "README.md",
        "curve.png",
        "evaluation/episodes.csv",
        "evaluation/summary.md",
        "evaluation/targets.md",
    ]:
        assert (TEAM / f).stat().st_size > 0, f
    for role in ("leader", "follower"):
        for f in ("policy.pth", "normalization.json", "training.json"):
            assert (TEAM / role / f).stat().st_size > 0, (role, f)


@pytest.mark.parametrize("role", ["leader", "follower"])
def test_team_actor_loads_as_a_single_agent_policy(role):
    policy = pf.load_trained(TEAM / role, role)
    assert policy.env_kwargs["action_mode"] == "residual"
    dim = 24 if role == "leader" else 15
    act = policy.make_act(None)(np.zeros(dim, np.float32))
    assert act.shape == (2,) and act.dtype == np.float32 and np.all(np.abs(act) <= 1)


def test_team_pair_reproduces_its_table():
    E = evaluate_team()
    rows = table(TEAM / "evaluation/episodes.csv")
    pairs = [
        load_pair(name="baseline"),
        load_pair(TEAM, name="team"),
    ]
    episodes = E.evaluate_pairs(pairs, ["noise1"], SEEDS)
    assert len(episodes) == 4
    assert_matches(episodes, rows)


def test_single_agent_leader_in_the_team_env_reproduces_its_own_table():
    E = evaluate_team()
    rows = table(ROOT / "train/policies/leader/evaluation/episodes.csv")
    pair = load_pair(leader=ROOT / "train/policies/leader", name="leader")
    assert pair.learned == ["leader"]
    assert_matches(E.evaluate_pairs([pair], ["noise1"], SEEDS[:1]), rows)


def test_evaluate_team_flies_the_episodes_of_evaluate_team_cli(tmp_path, monkeypatch):
    # One team evaluation: the script's named pair gives the bits of the `evaluate --team` grid
    # (pairing.team_jobs), a task file named relative to the repository from any directory.
    from tandemlift import grid, pairing
    from tandemlift.episodes import batch_jobs

    E = evaluate_team()
    monkeypatch.chdir(tmp_path)
    heldout = "tasks/scenarios/heldout/circle.toml"
    pair = load_pair(TEAM, name="team")
    episodes = E.evaluate_pairs([pair], ["noise1", heldout], SEEDS)
    assert [(e.scenario, e.seed) for e in episodes] == [
        (sc, s) for sc in ("noise1", heldout) for s in SEEDS
    ]
    jobs = pairing.team_jobs(
        [pair.seats[0]], [pair.seats[1]], ["noise1", str(ROOT / heldout)], SEEDS
    )
    cli = ev.episodes_of(grid.run(batch_jobs(jobs)))
    by_key = {(ev.scenario_label(e.scenario), e.seed): e for e in cli}
    for e in episodes:
        twin = by_key[(ev.scenario_label(e.scenario), e.seed)]
        assert e.rmse == twin.rmse and e.failure == twin.failure and e.duration == twin.duration

    flown, run = [], grid.run
    monkeypatch.setattr(grid, "run", lambda jobs, **kw: flown.extend(jobs) or run(jobs))
    again = E.evaluate_pairs([pair], ["noise1", heldout], SEEDS, reuse=episodes)
    assert not flown and all(a is b for a, b in zip(again, episodes, strict=True))
