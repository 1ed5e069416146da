"""Hostile tasks and policy folders: every accepted input ends in bounded time and memory, every
refused one with one line naming the key, its value and the bound (``docs/ROBUSTNESS.md``).

The examples are each a test; the property tests generate ``[task]`` tables and policy-folder
network descriptions with extreme and huge values and try each in a worker process
(``tests/hostile_worker.py``) whose data segment is capped at ``DATA_LIMIT``: an allocation past
it aborts the worker, and the test fails with the input that did it.
"""

from __future__ import annotations

import json
import math
import os
import resource
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import pytest
from hypothesis import HealthCheck, event, given, note, seed, settings
from hypothesis import strategies as st

from tandemlift import _core
from tandemlift.cli import main
from tandemlift.policy_files import PolicyLoadError, load_trained

ROOT = Path(__file__).resolve().parent.parent
FOLLOWER_POLICY = ROOT / "train" / "policies" / "follower"
MAP = ROOT / "tasks" / "maps" / "obstacles38.txt"

#: The worker's data segment cap (heap and anonymous maps).
DATA_LIMIT = 3 << 30
#: The peak resident memory any accepted input may bring the worker to [MiB].
PEAK_RSS_MIB = 1024
#: Longest a single input may take in the worker [s] (a 64-piece reference solves in ~2 s,
#: four times over: retimed, for the run and for the env).
REQUEST_SECONDS = 90.0

CIRCLE = (
    '[task]\n[task.reference]\nkind = "circle"\ncenter = [0, 0]\n'
    "radius = {r}\nspeed = {v}\nlaps = {laps}\n"
)
LINE = '[task]\n[task.reference]\nkind = "line"\nstart = [0, 0]\nend = [5, 0]\nspeed = 1\n'


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tandemlift: error: "), err
    return lines[0]


# -- the examples --------------------------------------------------------------------------------

EXAMPLES = {
    "laps": (CIRCLE.format(r=6, v=0.6, laps="1e9"), ["task.reference.laps", "1e9", "1000"]),
    "pieces": (CIRCLE.format(r=6, v=0.6, laps=10), ["laps", "120 minimum-snap pieces", "64"]),
    "fast": (CIRCLE.format(r=6, v="1e6", laps=1), ["task.reference.speed", "1e6", "100"]),
    "tiny": (CIRCLE.format(r="1e-9", v=0.6, laps=1), ["task.reference.radius", "1e-9"]),
    "short": (CIRCLE.format(r=0.001, v=1, laps=1), ["shorter than one control period"]),
    "slow": (CIRCLE.format(r=6, v="1e-12", laps=1), ["task.reference.speed", "1e-12"]),
    "long": (CIRCLE.format(r=6, v=0.001, laps=1), ["task.episode.duration", "3600"]),
    "hold": (LINE + "[task.episode]\nhold = 1e9\n", ["task.episode.hold", "1e9", "86400"]),
    "switch": (
        LINE + "[task.switch]\ntime = 1e12\npoints = [[1, 1]]\nsegment_times = [2]\n",
        ["task.switch.time", "1e12", "86400"],
    ),
    "lemniscate": (
        LINE.replace('kind = "line"\nstart = [0, 0]\nend = [5, 0]', 'kind = "lemniscate"')
        + "center = [0, 0]\nwidth = 1e9\nheight = 5\n",
        ["task.reference.width", "1e9", "10000"],
    ),
    "waypoints": (
        '[task]\n[task.reference]\nkind = "waypoints"\nspeed = 1\npoints = ['
        + ",".join(f"[{k % 10},{k % 3}]" for k in range(100_000))
        + "]\n",
        ["task.reference.points", "100000 points", "65"],
    ),
}


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_a_hostile_task_is_one_line_through_the_cli(name, tmp_path, capsys):
    text, words = EXAMPLES[name]
    f = tmp_path / f"{name}.toml"
    f.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(f), "--out", str(out), "--no-plots"]) == 2
    line = one_line_error(capsys)
    assert all(w in line for w in words), line
    assert not out.exists(), "nothing is written for a refused task"


@pytest.mark.parametrize("name", ["laps", "waypoints", "fast", "long"])
def test_a_hostile_task_is_refused_by_gym_make(name, tmp_path):
    text, words = EXAMPLES[name]
    f = tmp_path / f"{name}.toml"
    f.write_text(text)
    with pytest.raises(_core.InvalidArgumentError) as e:
        gym.make("TandemLift/Follower-v0", scenario=str(f)).reset(seed=0)
    assert all(w in str(e.value) for w in words), e.value
    assert "\n" not in str(e.value)


def test_a_long_task_within_its_duration_flies(tmp_path):
    f = tmp_path / "long.toml"
    f.write_text(EXAMPLES["long"][0] + "[task.episode]\nduration = 20000\n")
    run = _core.BaselineRun(str(f), seed=0)
    assert run.duration == 20000.0
    run.advance(0.1)
    assert run.time > 0.09


def test_a_negative_sub_env_index_is_an_invalid_argument():
    from tandemlift.envs import TeamVectorEnv

    env = TeamVectorEnv(num_envs=2)
    env.reset(seed=0)
    for bad in (-1, 2, 2**70):
        with pytest.raises(_core.InvalidArgumentError, match="index.*must be in 0..=1"):
            env.schedule_leader_reference(bad, [(1.0, 1.0)], [2.0])
    with pytest.raises(TypeError, match="index"):
        env.schedule_leader_reference(1.5, [(1.0, 1.0)], [2.0])
    with pytest.raises(_core.InvalidArgumentError, match="past the episode's bound"):
        env.schedule_leader_reference(0, [(1.0, 1.0)], [1e6])
    with pytest.raises(_core.InvalidArgumentError, match="69 points, more than the bound of 64"):
        env.schedule_leader_reference(0, [(k, 0.0) for k in range(1, 70)], [1.0] * 69)
    env.schedule_leader_reference(1, [(1.0, 1.0)], [2.0])  # the env is still usable
    env.close()


def huge_policy_folder(tmp_path: Path, **ppo) -> Path:
    folder = tmp_path / "policy"
    shutil.copytree(FOLLOWER_POLICY, folder, ignore=shutil.ignore_patterns("evaluation", "*.png"))
    record = json.loads((folder / "training.json").read_text())
    record["config"]["ppo"].update(ppo)
    (folder / "training.json").write_text(json.dumps(record))
    return folder


@pytest.mark.parametrize(
    "ppo, words",
    [
        ({"net_arch": [10**9]}, ["a layer of 1000000000 units", "4096"]),
        ({"net_arch": [64] * 100}, ["100 layers", "16"]),
        ({"net_arch": [4096] * 16}, ["parameters, more than 33554432"]),
        ({"log_std_init": 1e300}, ["log_std_init", "[-20.0, 2.0]"]),
    ],
)
def test_a_huge_network_is_one_line(tmp_path, capsys, ppo, words):
    folder = huge_policy_folder(tmp_path, **ppo)
    with pytest.raises(PolicyLoadError) as e:
        load_trained(folder, "follower")
    assert all(w in str(e.value) for w in words) and "\n" not in str(e.value), e.value
    argv = ["evaluate", "--role", "follower", "--policy", str(folder), "--scenarios", "S"]
    assert main([*argv, "--seeds", "1", "--out", str(tmp_path / "ev")]) == 2
    line = one_line_error(capsys)
    assert all(w in line for w in words), line


def test_ctrl_c_ends_a_long_run_at_once_with_flat_memory(tmp_path):
    f = tmp_path / "day.toml"
    f.write_text(
        '[task]\n[task.reference]\nkind = "line"\nstart = [0, 0]\nend = [50, 0]\n'
        "speed = 0.001\n[task.episode]\nduration = 86400\n"
    )
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "tandemlift.cli", "run", str(f), "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def rss_mib() -> float:
        status = Path(f"/proc/{proc.pid}/status").read_text()
        return (
            int(next(ln for ln in status.splitlines() if ln.startswith("VmRSS")).split()[1]) / 1024
        )

    try:
        deadline = time.monotonic() + 60
        while not (out / "trace.csv").exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(2.0)
        early, rows_early = rss_mib(), len((out / "trace.csv").read_bytes().splitlines())
        time.sleep(6.0)
        late, rows_late = rss_mib(), len((out / "trace.csv").read_bytes().splitlines())
        proc.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        _, err = proc.communicate(timeout=30)
        stopped = time.monotonic() - t0
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert stopped < 5.0, f"took {stopped:.1f} s to stop after SIGINT"
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["failure"].startswith("interrupted (SIGINT)")
    # The trace went to disk as it was flown (16 bytes a row stay for the metrics); a kept trace
    # would grow by about 0.5 kB a row.
    grown_rows = rows_late - rows_early
    assert grown_rows > 1000, (rows_early, rows_late)
    assert late - early < 2 + grown_rows * 0.1 / 1024, (early, late, grown_rows)
    assert metrics["duration"] > 10


# -- the property tests ----------------------------------------------------------------------------


class Worker:
    """``tests/hostile_worker.py`` under the data cap, restarted after it dies."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None

    def _start(self) -> subprocess.Popen:
        def cap() -> None:
            resource.setrlimit(resource.RLIMIT_DATA, (DATA_LIMIT, DATA_LIMIT))

        env = dict(os.environ, PYTHONFAULTHANDLER="1")
        return subprocess.Popen(
            [sys.executable, str(Path(__file__).with_name("hostile_worker.py"))],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=cap,
            env=env,
        )

    def ask(self, request: dict) -> dict:
        if self.proc is None or self.proc.poll() is not None:
            self.proc = self._start()
        self.proc.stdin.write(json.dumps(request) + "\n")
        self.proc.stdin.flush()
        ready, _, _ = select.select([self.proc.stdout], [], [], REQUEST_SECONDS)
        if not ready:
            self.proc.kill()
            pytest.fail(f"no answer within {REQUEST_SECONDS} s to {request}")
        line = self.proc.stdout.readline()
        if not line:
            code = self.proc.wait()
            err = self.proc.stderr.read()[-3000:]
            self.proc = None
            pytest.fail(f"the worker died (exit {code}) on {request}:\n{err}")
        return json.loads(line)

    def close(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture(scope="module")
def worker():
    w = Worker()
    yield w
    w.close()


def check_answer(answer: dict, text: str) -> None:
    note(json.dumps({k: v for k, v in answer.items() if k != "traceback"})[:2000])
    assert answer["peak_rss_mib"] < PEAK_RSS_MIB, answer["peak_rss_mib"]
    event("refused" if "error" in answer else "accepted")
    if "error" in answer:
        assert "ValueError" in answer["mro"] or "TandemLiftError" in answer["mro"], answer
        message = answer["message"]
        assert "\n" not in message and message, message
        assert "internal error" not in message and "panicked" not in message, message
        return
    ok = answer["ok"]
    if "duration" in ok:  # a task that was accepted flies, for a bounded time
        assert 0.01 <= ok["duration"] <= 86_400, ok
        assert ok["rows"] >= 1 and ok["time"] > 0 and ok["metrics_duration"] >= 0, (ok, text)


# Numbers a hand-made file might hold: huge, tiny, negative, non-finite, and (five times as
# often, so that a fair share of the tables is accepted and flown) ordinary ones.
HOSTILE = st.sampled_from(
    [0, -1, 1e-300, 1e-12, 1e-9, 1e-3, 0.01, 64, 1e3, 1e4, 1e6, 1e9, 1e12, 1e300, -1e300]
    + [math.inf, -math.inf, math.nan]
)
ORDINARY = st.floats(0.3, 5.0)
NUMBERS = st.integers(0, 5).flatmap(lambda k: HOSTILE if k == 3 else ORDINARY)
COUNTS = st.integers(0, 5).flatmap(
    lambda k: st.sampled_from([0, 1, 64, 65, 66, 1000] if k == 3 else [2, 3, 5, 8])
)


def toml_number(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(float(x))


@st.composite
def points(draw, count=COUNTS) -> str:
    n = draw(count)
    # A hostile first point, then ordinary ones (a long list stays a small file).
    first = f"[{toml_number(draw(NUMBERS))}, {toml_number(draw(NUMBERS))}]"
    rest = [f"[{k * 0.7}, {(k % 3) * 0.4}]" for k in range(1, n)]
    return "[" + ", ".join([first, *rest][:n]) + "]"


@st.composite
def task_tables(draw) -> str:
    kind = draw(st.sampled_from(["waypoints", "line", "circle", "lemniscate", "rounded_rectangle"]))
    lines = ["[task]"]
    if draw(st.booleans()):
        lines.append(f"altitude = {toml_number(draw(NUMBERS))}")
    lines += ["[task.reference]", f'kind = "{kind}"']
    keys = {
        "waypoints": ["speed"],
        "line": ["speed", "laps"],
        "circle": ["radius", "speed", "laps", "start_angle"],
        "lemniscate": ["width", "height", "speed", "laps", "heading"],
        "rounded_rectangle": ["width", "height", "corner_radius", "speed", "laps"],
    }[kind]
    for k in keys:
        if draw(st.integers(0, 5)) != 3:  # mostly present
            lines.append(f"{k} = {toml_number(draw(NUMBERS))}")
    if kind == "waypoints":
        lines.append(f"points = {draw(points())}")
        if "speed =" not in "\n".join(lines):
            times = [toml_number(draw(NUMBERS)) for _ in range(draw(COUNTS))]
            lines.append(f"segment_times = [{', '.join(times)}]")
    elif kind == "line":
        lines += ["start = [0, 0]", f"end = [{toml_number(draw(NUMBERS))}, 1]"]
    else:
        lines.append(f"center = [{toml_number(draw(NUMBERS))}, 0]")
    if kind != "waypoints" and draw(st.integers(0, 3)) == 1:
        n = draw(st.sampled_from([1, 2, 3]))
        times = ", ".join(toml_number(draw(NUMBERS)) for _ in range(n))
        lines += [
            "[task.switch]",
            f"time = {toml_number(draw(NUMBERS))}",
            f"points = {draw(points(st.just(n)))}",
            f"segment_times = [{times}]",
        ]
    if draw(st.booleans()):
        lines.append("[task.episode]")
        for k in ["hold", "duration", "max_tracking_error", "max_slack_time", "max_tilt_deg"]:
            if draw(st.integers(0, 2)) == 0:
                lines.append(f"{k} = {toml_number(draw(NUMBERS))}")
    return "\n".join(lines) + "\n"


@st.composite
def world_tables(draw) -> str:
    lines = [
        "[task]",
        "[task.world]",
        f'map = "{MAP.name}"',
        f"resolution = {toml_number(draw(st.sampled_from([0.5, 1, 1e-3, 1e-9, 1e9, math.nan])))}",
        "start = [3.0, 10.0, 0.0]",
        f"goal = [{toml_number(draw(st.sampled_from([34.0, 1e9, -3.0, math.inf])))}, 10.0, 0.0]",
    ]
    for k in ["sensing_range", "settle_time", "goal_tolerance"]:
        if draw(st.booleans()):
            lines.append(f"{k} = {toml_number(draw(NUMBERS))}")
    lines.append("[task.world.planning]")
    for k in ["v_max", "waypoint_spacing", "min_radius", "margin", "bar_radius"]:
        if draw(st.integers(0, 2)) == 0:
            lines.append(f"{k} = {toml_number(draw(NUMBERS))}")
    for _ in range(draw(st.sampled_from([0, 1, 2, 1025]))):
        t = toml_number(draw(NUMBERS))
        lines += ["[[task.world.popups]]", f"time = {t}", "min = [12.0, 8.0]", "max = [14.0, 12.0]"]
    return "\n".join(lines) + "\n"


PROPERTY = settings(
    max_examples=40,
    deadline=None,
    derandomize=False,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)


# A fixed seed: the same examples on every run (derandomize's own draws few accepted tables).
@seed(20261221)
@settings(PROPERTY, max_examples=80)
@given(text=st.one_of(task_tables(), task_tables(), world_tables()))
def test_fuzz_task_tables(worker, tmp_path_factory, text):
    folder = tmp_path_factory.mktemp("task")
    shutil.copy(MAP, folder / MAP.name)
    f = folder / "task.toml"
    f.write_text(text)
    note(text[:3000])
    check_answer(worker.ask({"task": str(f)}), text)


HUGE = st.sampled_from([0, 1, 64, 4096, 4097, 10**5, 10**9, 10**18, -3])


@seed(20261221)
@PROPERTY
@given(
    net_arch=st.one_of(
        st.lists(HUGE, max_size=3), st.lists(st.sampled_from([64, 256]), max_size=40)
    ),
    log_std=NUMBERS,
)
def test_fuzz_policy_network_fields(worker, tmp_path_factory, net_arch, log_std):
    folder = huge_policy_folder(
        tmp_path_factory.mktemp("p"), net_arch=net_arch, log_std_init=log_std
    )
    check_answer(worker.ask({"policy": str(folder), "role": "follower"}), str(net_arch))
