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
