"""The evaluation stack's pieces: the roles registry, seats and lineups, the episode record."""

from __future__ import annotations

import math

import pytest

from tandemlift import evaluate as ev
from tandemlift import roles
from tandemlift.episodes import Episode, read_episodes
from tandemlift.seats import Lineup, Seat, seat_of


def test_the_roles_registry_matches_the_envs_tables():
    from tandemlift.envs import ROLES as ROLE_OF_ENV_ID

    assert ROLE_OF_ENV_ID == roles.ROLE_OF_ENV_ID
    assert set(roles.ENV_IDS) == set(roles.ROLES)
    team = pytest.importorskip("tandemlift.envs.team")
    assert team.AGENTS == roles.ROLES


def test_a_seat_and_a_lineup_refuse_roles_that_are_not_there():
    with pytest.raises(ValueError, match="unknown role 'pilot'"):
        Seat("pilot")
    with pytest.raises(ValueError, match="one seat or"):
        Lineup((Seat("follower"), Seat("leader")), "backwards")
    with pytest.raises(ValueError, match="not a leader one"):
        seat_of(Seat("follower"), "leader")


def test_lineups_are_named_for_the_tables():
    lead, follow = Seat("leader", "pilot"), Seat("follower")
    assert Lineup.pair(lead, follow).name == "pilot + baseline"
    assert Lineup.pair(lead, follow, "team").name == "team"
    assert Lineup.single(follow).name == "baseline" and not Lineup.single(follow).team
    assert Lineup.pair(lead, follow).learned == []
    kw = Lineup.single(ev.baseline("follower")).env_kwargs("S", "paper")
    assert kw == {"action_mode": "replace", "scenario": "S", "gains": "paper", "record_trace": True}


def test_episodes_csv_reads_back_as_it_was_written(tmp_path):
    metrics = {"rmse": {m: 0.125 * (i + 1) for i, m in enumerate(ev.METRICS)}, "duration": 56.0}
    flown = Episode.from_metrics("a + b", "noise1", 3, "tuned", metrics)
    crashed = Episode.from_metrics("a + b", "noise1", 4, "tuned", {**metrics, "failure": "crash"})
    lost = Episode.failed("a + b", "noise1", 5, "tuned", "RuntimeError: gone")
    ev.write_outputs([flown, crashed, lost], tmp_path)
    back = read_episodes(tmp_path / "episodes.csv")
    assert [(e.policy, e.scenario, e.seed, e.failure, e.gains) for e in back] == [
        ("a + b", "noise1", 3, None, "tuned"),
        ("a + b", "noise1", 4, "crash", "tuned"),
        ("a + b", "noise1", 5, "job failed: RuntimeError: gone", "tuned"),
    ]
    assert back[0].rmse == flown.rmse and back[0].duration == 56.0
    assert all(math.isnan(v) for v in back[2].rmse.values()) and math.isnan(back[2].duration)


def test_batch_jobs_group_a_lineups_seeds_and_put_them_back_in_table_order():
    from tandemlift.episodes import batch_jobs, grid_jobs, place_episodes

    lineups = [Lineup.single(Seat("follower")), Lineup.single(Seat("follower", "other"))]
    jobs = grid_jobs(lineups, ["S", "U"], [4, 5, 6], keep_traces=True, replay_seeds=[6])
    batches = batch_jobs(jobs, most=2)
    assert [(b.scenario, b.lineup.name, b.seeds) for b in batches] == [
        ("S", "baseline", [4, 5]),
        ("S", "baseline", [6]),
        ("S", "other", [4, 5]),
        ("S", "other", [6]),
        ("U", "baseline", [4, 5]),
        ("U", "baseline", [6]),
        ("U", "other", [4, 5]),
        ("U", "other", [6]),
    ]
    assert batches[0].keep_seeds == [4] and batches[1].keep_seeds == [6]
    # Each batch's episodes return to the job's place; a failed batch gives a row per episode.
    results = [
        (b, [Episode.failed(b.lineup.name, b.scenario, s, "tuned", "none") for s in b.seeds], None)
        for b in batches[1:]
    ]
    results.append((batches[0], None, "RuntimeError: lost"))
    placed = place_episodes(results)
    assert [(e.scenario, e.seed, e.policy) for e in placed] == [
        (j.scenario, j.seed, j.lineup.name) for j in jobs
    ]
    assert placed[0].failure == placed[2].failure == "job failed: RuntimeError: lost"


def test_a_batched_evaluation_writes_the_files_of_one_episode_at_a_time(tmp_path):
    """Each policy's seeds in one native batch (the plants sharing Rapier worlds, a policy
    called per sub-env) fly the episodes of one env each, byte for byte."""
    from pathlib import Path

    from tandemlift import policy_files as pf

    root = Path(__file__).resolve().parents[1]
    policy = pf.load_trained(root / "train/policies/follower", "follower")
    policies = [ev.baseline("follower"), policy]
    runs = {}
    for alone in (True, False):
        out = tmp_path / ("alone" if alone else "batched")
        runs[alone], _ = ev.evaluate(
            "follower", policies, ["S"], [0, 1, 2], out=out, one_at_a_time=alone
        )
    for name in ("episodes.csv", "summary.csv", "summary.md"):
        alone, batched = ((tmp_path / d / name).read_bytes() for d in ("alone", "batched"))
        assert alone == batched, name
    kept = [(a, b) for a, b in zip(runs[True], runs[False], strict=True) if a.trace]
    assert len(kept) == 2, "the first seed's traces, one per policy"
    for a, b in kept:
        assert a.trace.keys() == b.trace.keys()
        assert all((a.trace[k] == b.trace[k]).all() for k in a.trace), a.policy
    assert len({e.rmse["x_e"] for e in runs[False]}) == 6, "six different episodes"


def test_a_policy_below_payload_force_flies_in_batches_as_alone():
    """A ctbr follower (four action components) in a native batch, alone and beside a baseline
    leader in the team batch: each seed's episode is its one-env flight, bit for bit."""
    from pathlib import Path

    from tandemlift.episodes import run_episodes
    from tandemlift.seats import load_seat

    root = Path(__file__).resolve().parents[1]
    ctbr = load_seat(root / "train/policies/follower_ctbr", "follower")
    pair = Lineup.pair(ev.baseline("leader"), ctbr)
    for lineup in (Lineup.single(ctbr), pair):
        batched = run_episodes(lineup, "S", [0, 1], rowwise=True)
        alone = run_episodes(lineup, "S", [0, 1], one_at_a_time=True)
        assert [e.rmse for e in batched] == [e.rmse for e in alone], lineup.name
        assert batched[0].rmse != batched[1].rmse
