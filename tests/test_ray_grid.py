"""The grid runner (tandemlift.grid) serially and on a local Ray started here: an evaluation
through Ray equals the serial one bit for bit (tables, plots, traces); a worker killed mid-grid
is retried; a job that keeps failing is reported, not lost; Ctrl-C keeps what has finished. On
the same Ray: env objects shipped to a task and to an actor arrive as fresh envs of their own
arguments."""

from __future__ import annotations

import os
import signal
import struct
import sys
from pathlib import Path

import numpy as np
import pytest

from tandemlift import episodes, grid
from tandemlift import evaluate as ev
from tandemlift import policy_files as pf

ray = pytest.importorskip("ray")

ROOT = Path(__file__).resolve().parents[1]
FOLLOWER = ROOT / "train/policies/follower"
pytestmark = pytest.mark.timeout(600)


@pytest.fixture(scope="module")
def local_ray():
    """A private two-CPU Ray for this module (``address="local"``: never another user's Ray on
    a shared machine), shut down after it. The test module's own jobs are pickled by value,
    since the workers cannot import ``tests/``."""
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level="warning")
    try:
        yield
    finally:
        ray.shutdown()
        ray.cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


def _same_episode(a: ev.Episode, b: ev.Episode) -> None:
    assert (a.policy, a.scenario, a.seed, a.failure, a.gains) == (
        b.policy,
        b.scenario,
        b.seed,
        b.failure,
        b.gains,
    )
    assert {k: _bits(v) for k, v in a.rmse.items()} == {k: _bits(v) for k, v in b.rmse.items()}
    assert _bits(a.duration) == _bits(b.duration)
    assert a.trace.keys() == b.trace.keys()
    for k in a.trace:
        assert np.asarray(a.trace[k]).tobytes() == np.asarray(b.trace[k]).tobytes(), k


# --- Jobs for the failure tests (pickled by value, see local_ray) ------------------------------


class Constant:
    def __init__(self, value):
        self.value = value

    def run(self):
        return self.value

    def label(self):
        return f"constant {self.value}"


class Raises(Constant):
    def run(self):
        raise ValueError(f"job {self.value} refuses")


class Interrupts(Constant):
    def run(self):
        raise KeyboardInterrupt


class KilledOnce:
    """Kills its own worker process (SIGKILL, as the OOM killer or a lost node would) the first
    time it runs, then runs ``job``: a worker dying in the middle of a grid."""

    def __init__(self, job, marker: Path):
        self.job, self.marker = job, marker

    def run(self):
        if not self.marker.exists():
            self.marker.write_text(str(os.getpid()))
            os.kill(os.getpid(), signal.SIGKILL)
        return self.job.run()

    def label(self):
        return self.job.label()


class AlwaysKilled(Constant):
    def run(self):
        os.kill(os.getpid(), signal.SIGKILL)


# --- Serial ---------------------------------------------------------------------------------------


def test_serial_grid_keeps_job_order_and_reports_a_failing_job():
    seen = []
    outcome = grid.run(
        [Constant(0), Raises(1), Constant(2)], on_result=lambda r, n: seen.append((r.index, n))
    )
    assert not outcome.interrupted and outcome.total == 3
    assert [r.value for r in outcome.results] == [0, None, 2]
    assert [r.index for r in outcome.failed] == [1]
    assert outcome.failed[0].error == "ValueError: job 1 refuses"
    assert seen == [(0, 1), (1, 2), (2, 3)]


def test_serial_grid_stops_at_ctrl_c_with_the_jobs_that_finished():
    outcome = grid.run([Constant(0), Constant(1), Interrupts(2), Constant(3)])
    assert outcome.interrupted and outcome.total == 4
    assert [r.value for r in outcome.results] == [0, 1]


def test_a_failed_episode_job_is_a_failure_row_not_a_lost_episode():
    (job,) = ev.episode_jobs("leader", [ev.baseline("leader")], ["S"], [3], keep_traces=False)
    outcome = grid.Outcome([grid.JobResult(0, job, error="WorkerCrashedError: gone")], 1, False)
    (e,) = ev.episodes_of(outcome)
    assert (e.policy, e.scenario, e.seed) == ("baseline", "S", 3)
    assert e.failure == "job failed: WorkerCrashedError: gone"
    assert all(np.isnan(v) for v in e.rmse.values())
    (row,) = ev.summarise([e])
    assert row["failure_rate"] == 1.0 and row["n"] == 1


def test_a_worker_with_other_versions_refuses_to_run():
    versions = grid.software()
    grid._check_software(versions)  # the same process: no difference
    with pytest.raises(grid.SoftwareMismatchError, match="numpy 0.0 on the driver"):
        grid._check_software({**versions, "numpy": "0.0"})


def test_cli_reports_failed_episodes_writes_the_rest_and_exits_1(tmp_path, monkeypatch, capsys):
    from tandemlift.cli import EXIT_FAILED_JOBS, main

    run_episodes = episodes.run_episodes

    def flaky(lineup, scenario, seeds, *args, **kwargs):
        if seeds == [1]:
            raise RuntimeError("the plant caught fire")
        return run_episodes(lineup, scenario, seeds, *args, **kwargs)

    monkeypatch.setattr(episodes, "run_episodes", flaky)
    argv = ["evaluate", "--role", "leader", "--policy", "baseline", "--scenarios", "S"]
    code = main([*argv, "--seeds", "3", "--out", str(tmp_path), "--one-at-a-time"])
    assert code == EXIT_FAILED_JOBS == 1
    err = capsys.readouterr().err
    assert "1 of 3 episodes failed" in err and "S seed 1 baseline: RuntimeError" in err
    rows = (tmp_path / "episodes.csv").read_text().splitlines()
    assert len(rows) == 4 and "job failed: RuntimeError: the plant caught fire" in rows[2]
    md = (tmp_path / "summary.md").read_text()
    assert "| S | baseline | 3 |" in md and "33 %" in md and "**Failed jobs**: 1 of 3" in md


def test_a_failed_batch_is_a_failure_row_for_each_of_its_episodes(tmp_path, monkeypatch, capsys):
    from tandemlift.cli import EXIT_FAILED_JOBS, main

    def broken(lineup, scenario, seeds, *args, **kwargs):
        raise RuntimeError("the batch caught fire")

    monkeypatch.setattr(episodes, "run_episodes", broken)
    argv = ["evaluate", "--role", "leader", "--policy", "baseline", "--scenarios", "S"]
    assert main([*argv, "--seeds", "3", "--out", str(tmp_path)]) == EXIT_FAILED_JOBS
    err = capsys.readouterr().err
    assert "3 of 3 episodes failed" in err and "S seeds 0,1,2 baseline: RuntimeError" in err
    rows = (tmp_path / "episodes.csv").read_text().splitlines()
    assert len(rows) == 4 and all("job failed: RuntimeError: the batch" in r for r in rows[1:])
    assert [r.split(",")[2] for r in rows[1:]] == ["0", "1", "2"]


# --- Through Ray ----------------------------------------------------------------------------------


def test_an_evaluation_through_ray_equals_the_serial_one_bit_for_bit(local_ray, tmp_path):
    """The same CLI command with and without --ray writes the same files, byte for byte (tables,
    plots), and the episodes (RMSEs, traces) are bitwise equal."""
    from tandemlift.cli import main

    argv = ["evaluate", "--role", "follower", "--policy", "baseline", "--policy", str(FOLLOWER)]
    argv += ["--scenarios", "S,U", "--seeds", "2", "--quiet"]
    assert main([*argv, "--out", str(tmp_path / "serial")]) == 0
    assert main([*argv, "--out", str(tmp_path / "ray"), "--ray"]) == 0
    files = sorted(p.name for p in (tmp_path / "serial").iterdir())
    assert {"episodes.csv", "summary.csv", "summary.md", "spread.png"} <= set(files)
    assert files == sorted(p.name for p in (tmp_path / "ray").iterdir())
    for name in files:
        a, b = ((tmp_path / d / name).read_bytes() for d in ("serial", "ray"))
        assert a == b, name

    policies = [ev.baseline("follower"), pf.load_trained(FOLLOWER, "follower")]
    serial, _ = ev.evaluate("follower", policies, ["S"], [5], out=tmp_path / "s2")
    through_ray, _ = ev.evaluate("follower", policies, ["S"], [5], out=tmp_path / "r2", ray="auto")
    assert len(serial) == len(through_ray) == 2 and serial[0].trace
    for a, b in zip(serial, through_ray, strict=True):
        _same_episode(a, b)


def test_a_worker_killed_mid_grid_is_retried(local_ray, tmp_path):
    jobs = ev.episode_jobs("leader", [ev.baseline("leader")], ["S"], [0, 1, 2], keep_traces=False)
    marker = tmp_path / "killed"
    killed = [jobs[0], KilledOnce(jobs[1], marker), jobs[2]]
    outcome = grid.run(killed, ray="auto")
    assert marker.exists(), "the job never killed its worker"
    assert not outcome.failed and not outcome.interrupted
    serial = grid.run(jobs)
    for a, b in zip(serial.results, outcome.results, strict=True):
        _same_episode(a.value, b.value)


def test_jobs_that_keep_dying_or_raise_are_reported_and_the_rest_run(local_ray):
    jobs = [Constant(0), AlwaysKilled(1), Raises(2), Constant(3)]
    outcome = grid.run(jobs, ray="auto", max_retries=1)
    assert not outcome.interrupted
    assert [r.index for r in outcome.results] == [0, 1, 2, 3]
    assert [r.value for r in outcome.results if r.ok] == [0, 3]
    died, raised = outcome.failed
    assert died.index == 1 and "Worker" in died.error and "\n" not in died.error
    assert raised.index == 2 and raised.error == "ValueError: job 2 refuses"


@ray.remote
def _fly_team(env, seed: int, steps: int) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    for _ in range(steps):
        obs, *_ = env.step({a: np.full(2, 0.3, np.float32) for a in env.agents})
    return obs["leader"]


@ray.remote
class _Flier:
    """An actor holding a single-agent env it was given."""

    def __init__(self, env):
        self.env = env

    def fly(self, seed: int, steps: int) -> np.ndarray:
        obs, _ = self.env.reset(seed=seed)
        for _ in range(steps):
            obs, *_ = self.env.step(np.full(2, -0.2, np.float32))
        return obs


def test_envs_shipped_to_ray_tasks_and_actors_fly_their_own_episodes(local_ray):
    import gymnasium as gym

    from tandemlift.envs import TeamParallelEnv

    team = TeamParallelEnv(scenario="figure8", max_episode_seconds=1.0, team_reward=True)
    remote = ray.get(_fly_team.remote(team, 4, 5))
    assert remote.tobytes() == ray.get(_fly_team.remote(team, 4, 5)).tobytes()
    local, _ = team.reset(seed=4)
    for _ in range(5):
        local, *_ = team.step({a: np.full(2, 0.3, np.float32) for a in team.agents})
    assert remote.tobytes() == local["leader"].tobytes()
    single = gym.make("TandemLift/Follower-v0", scenario="S", max_episode_seconds=1.0)
    flier = _Flier.remote(single)
    remote = ray.get(flier.fly.remote(1, 4))
    obs, _ = single.reset(seed=1)
    for _ in range(4):
        obs, *_ = single.step(np.full(2, -0.2, np.float32))
    assert remote.tobytes() == obs.tobytes()
    ray.kill(flier)
