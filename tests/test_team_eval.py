"""``tandemlift evaluate --team``: pairings of leader and follower policies (tandemlift.pairing,
tandemlift.seats)."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from tandemlift.episodes import run_episodes
from tandemlift.seats import Lineup, Seat, load_seats

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "train" / "policies"


def run_cli(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "tandemlift.cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def rows(file: Path) -> list[dict[str, str]]:
    with open(file) as f:
        return list(csv.DictReader(f))


def test_a_pair_with_a_baseline_seat_equals_the_single_agent_evaluation():
    # The team env with one seat on the baseline is that policy's single-agent env: the same
    # episodes, bit for bit, as `evaluate --role`.
    leader = load_seats([str(SHIPPED / "leader")], "leader")
    base = load_seats(["baseline"], "follower")
    for lp in (*leader, *load_seats(["baseline"], "leader")):
        (team,) = run_episodes(Lineup.pair(lp, base[0]), "S", [1])
        (single,) = run_episodes(Lineup.single(lp), "S", [1])
        assert team.rmse == single.rmse, lp.name
        assert team.failure == single.failure and team.duration == single.duration


def test_evaluate_team_writes_the_tables_and_the_pairing_matrix(tmp_path):
    out = tmp_path / "pairs"
    seats = ["baseline", SHIPPED / "leader", "baseline", SHIPPED / "follower"]
    flags = ["--leader", "--leader", "--follower", "--follower"]
    pairs = [str(a) for flag, seat in zip(flags, seats, strict=True) for a in (flag, seat)]
    grid = ["--scenarios=S", "--seeds=2", f"--out={out}", "--quiet"]
    r = run_cli("evaluate", "--team", *pairs, *grid)
    assert r.returncode == 0, r.stderr
    for f in ("episodes.csv", "summary.md", "pairing.csv", "pairing.md", "pairing.png"):
        assert (out / f).stat().st_size > 0, f
    episodes = rows(out / "episodes.csv")
    assert len(episodes) == 2 * 2 * 2
    assert {e["policy"] for e in episodes} == {
        "baseline + baseline",
        "baseline + follower",
        "leader + baseline",
        "leader + follower",
    }
    matrix = rows(out / "pairing.csv")
    assert [(m["leader"], m["follower"]) for m in matrix] == [
        ("baseline", "baseline"),
        ("baseline", "follower"),
        ("leader", "baseline"),
        ("leader", "follower"),
    ]
    pair = [e for e in episodes if e["policy"] == "leader + follower"]
    mean = sum(float(e["eta2"]) for e in pair) / len(pair)
    assert float(matrix[3]["eta2_mean"]) == pytest.approx(mean, abs=1e-6)
    assert "leader \\ follower" in (out / "pairing.md").read_text()


def test_team_arguments_are_checked(tmp_path):
    r = run_cli("evaluate", "--team", "--leader", "baseline", "--out", str(tmp_path / "a"))
    assert r.returncode == 2 and "--follower" in r.stderr
    r = run_cli("evaluate", "--leader", "baseline", "--out", str(tmp_path / "b"))
    assert r.returncode == 2 and "--role" in r.stderr
    r = run_cli(
        "evaluate",
        "--team",
        "--leader",
        str(SHIPPED / "follower"),
        "--follower",
        "baseline",
        "--out",
        str(tmp_path / "c"),
    )
    assert r.returncode == 2 and "not the leader" in r.stderr


def test_players_that_cannot_share_an_env_are_refused():
    leader = load_seats([str(SHIPPED / "leader")], "leader")[0]
    follower = load_seats([str(SHIPPED / "follower")], "follower")[0]
    follower.policy.env_kwargs = {**follower.policy.env_kwargs, "action_repeat": 2}
    with pytest.raises(ValueError, match="disagree on action_repeat"):
        Lineup.pair(leader, follower).env_kwargs("S", "tuned")
    kw = Lineup.pair(leader, Seat("follower")).env_kwargs("S", "tuned")
    assert kw["leader_action_mode"] == "residual" and "action_mode" not in kw


def test_a_batched_team_evaluation_writes_the_files_of_one_episode_at_a_time(tmp_path):
    """Each pair's seeds in one team batch, every learned seat called on each sub-env's row
    alone, write the files of one episode per env, byte for byte."""
    team = SHIPPED / "team"
    pairs = ["--leader", str(team / "leader"), "--follower", str(team / "follower")]
    grid = ["--scenarios=S", "--seeds=3", "--quiet"]
    for mode, extra in (("alone", ["--one-at-a-time"]), ("batched", [])):
        r = run_cli("evaluate", "--team", *pairs, *grid, f"--out={tmp_path / mode}", *extra)
        assert r.returncode == 0, r.stderr
    names = sorted(p.name for p in (tmp_path / "alone").iterdir())
    assert {"episodes.csv", "summary.csv", "pairing.csv"} <= set(names)
    for name in names:
        alone, batched = ((tmp_path / d / name).read_bytes() for d in ("alone", "batched"))
        assert alone == batched, name
    assert len({e["x_e"] for e in rows(tmp_path / "batched" / "episodes.csv")}) == 3
