"""Bad input and bad luck: seeds, actions, the env API's edges, the command line's arguments,
failed, NaN-producing and interrupted runs (docs/ROBUSTNESS.md)."""

from __future__ import annotations

import argparse
import json
import math
import os
import queue
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from line_pump import line_queue

import tandemlift
from tandemlift import TandemLiftError, _core, cli, envs
from tandemlift.cli import main

IDS = ["TandemLift/Leader-v0", "TandemLift/Follower-v0"]
SHORT = dict(scenario="S", max_episode_seconds=0.5)
U64 = 2**64


def make(kind: str, n: int = 2, **kw):
    """A single env, a vector env of ``n`` or an SB3 vec env of ``n`` (unwrapped)."""
    kw = {**SHORT, **kw}
    if kind == "single":
        return gym.make(IDS[0], **kw).unwrapped
    if kind == "vector":
        return gym.make_vec(IDS[0], num_envs=n, vectorization_mode="vector_entry_point", **kw)
    return envs.make_sb3_vec_env(IDS[0], n_envs=n, **kw)


def zeros(kind: str, n: int = 2) -> np.ndarray:
    return np.zeros(2 if kind == "single" else (n, 2), np.float32)


# 1. Seeds: u64 everywhere, lists on the vector env, one Python check.


def test_vector_env_takes_a_list_of_seeds():
    vec = gym.make_vec(IDS[0], num_envs=4, vectorization_mode="vector_entry_point", **SHORT)
    obs, _ = vec.reset(seed=[0, 1, 2, 3])
    acts = np.tile(np.float32([0.5, -0.5]), (4, 1))
    listed = [vec.step(acts)[0] for _ in range(5)]
    vec.reset(seed=0)  # the same as [0, 1, 2, 3]
    as_int = [vec.step(acts)[0] for _ in range(5)]
    assert np.array_equal(np.array(listed), np.array(as_int))
    # Each entry is its own seed, None draws from the sub-env's stream.
    vec.reset(seed=[7, None, 7, 3])
    a = vec.step(acts)[0]
    assert np.array_equal(a[0], a[2]) and not np.array_equal(a[0], a[3])
    vec.reset(seed=(5, 6, 7, 8))
    vec.reset(seed=np.arange(4, dtype=np.uint64))
    with pytest.raises(ValueError, match="seeds"):  # Rust: the list's length
        vec.reset(seed=[0, 1])
    with pytest.raises(ValueError, match=r"seed\[2\]"):
        vec.reset(seed=[0, 1, -1, 3])
    with pytest.raises(TypeError, match=r"seed\[1\]"):
        vec.reset(seed=[0, 1.5, 2, 3])


@pytest.mark.parametrize("kind", ["single", "vector", "sb3"])
def test_the_largest_seeds_work(kind):
    env = make(kind, n=3)
    top = U64 - 3 if kind != "single" else U64 - 1  # the last sub-env gets U64 - 1
    if kind == "sb3":
        env.seed(top)
        env.reset()
    else:
        env.reset(seed=top)
        env.reset(seed=np.uint64(top))
    env.close()


@pytest.mark.parametrize("kind", ["single", "vector", "sb3"])
@pytest.mark.parametrize("seed", [U64, -1, 10**30, -(10**30)])
def test_a_seed_outside_u64_is_a_value_error_naming_it(kind, seed):
    env = make(kind)
    with pytest.raises(ValueError, match=r"seed.*\[0, 2\*\*64\)") as e:
        env.seed(seed) if kind == "sb3" else env.reset(seed=seed)
    assert isinstance(e.value, _core.InvalidArgumentError)
    assert str(seed) in str(e.value)


@pytest.mark.parametrize("kind", ["vector", "sb3"])
def test_seed_plus_sub_env_index_must_stay_below_2_64(kind):
    env = make(kind, n=4)
    for seed in (U64 - 3, U64 - 1):  # s + 3 >= 2**64
        with pytest.raises(ValueError, match=r"seed \+ num_envs - 1 must be < 2\*\*64"):
            env.seed(seed) if kind == "sb3" else env.reset(seed=seed)
    env.seed(U64 - 4) if kind == "sb3" else env.reset(seed=U64 - 4)


@pytest.mark.parametrize("kind", ["single", "vector", "sb3"])
@pytest.mark.parametrize("seed", [True, False, np.True_, 1.0, "3", b"3"])
def test_a_seed_that_is_not_an_int_is_a_type_error_naming_it(kind, seed):
    env = make(kind)
    with pytest.raises(TypeError, match="seed"):
        env.seed(seed) if kind == "sb3" else env.reset(seed=seed)


def test_baseline_run_and_run_baseline_take_u64_seeds():
    _, metrics = tandemlift.run_baseline("S", seed=U64 - 1)
    assert metrics["seed"] == U64 - 1
    for bad in (U64, -1):
        with pytest.raises(_core.InvalidArgumentError, match="seed"):
            tandemlift.run_baseline("S", seed=bad)
        with pytest.raises(_core.InvalidArgumentError, match="seed"):
            _core.BaselineRun("S", seed=bad)
    with pytest.raises(TypeError, match="seed"):
        tandemlift.run_baseline("S", seed=True)


def test_cli_run_takes_any_u64_seed(tmp_path, capsys):
    out = tmp_path / "top"
    assert main(["run", "S", "--out", str(out), "--seed", str(2**63), "--no-plots"]) == 0
    assert json.loads((out / "metrics.json").read_text())["seed"] == 2**63
    assert main(["run", "S", "--out", str(out), "--seed", str(U64 - 1), "--no-plots"]) == 0
    capsys.readouterr()
    for bad in (str(U64), "-1", "1.5", "x"):
        assert main(["run", "S", "--out", str(tmp_path / "bad"), "--seed", bad]) == 2
        err = capsys.readouterr().err
        assert "--seed" in err and "[0, 2**64)" in err and "Traceback" not in err
        assert not (tmp_path / "bad").exists()


def test_sub_env_counts_are_checked_by_rust_only():
    # No Python copy of the count check is left: Rust's messages (naming the count) arrive.
    with pytest.raises(_core.InvalidArgumentError, match="num_envs"):
        envs.TandemLiftVectorEnv(num_envs=-1)
    with pytest.raises(TypeError, match="num_envs"):
        envs.TandemLiftVectorEnv(num_envs=np.float64(2.0))
    vec = envs.TandemLiftVectorEnv(num_envs=np.int64(3), **SHORT)
    assert vec.num_envs == 3 and type(vec.num_envs) is int
    with pytest.raises(_core.InvalidArgumentError, match="n_envs"):
        envs.make_sb3_vec_env(IDS[0], n_envs=0)
    assert not hasattr(envs._batch, "check_count")


# 2. NaN metrics are printed as '-' and written as null.


def test_the_table_prints_missing_and_non_finite_metrics():
    metrics = {"rmse": {"x_e": None, "y_e": float("nan"), "eta1": float("inf"), "eta2": 0.5}}
    table = cli.format_table("figure8", metrics)
    rows = {r.split("|")[1].strip(): r for r in table.splitlines()[2:]}
    assert "| - |" in rows["x_e"]
    assert "| nan |" in rows["y_e"]
    assert "| inf |" in rows["eta1"]
    assert "| 0.500 |" in rows["eta2"]
    assert cli.format_value(None, ".2f", "m") == "-"
    assert cli.format_value(np.float64("nan")) == "nan"


def test_metrics_json_writes_nan_and_inf_as_null(tmp_path):
    metrics = {
        "rmse": {"x_e": float("nan"), "y_e": np.float64(0.25), "eta1": None},
        "max_abs": {"x_e": float("-inf")},
        "list": [1.0, float("inf"), np.int64(3)],
        "seed": U64 - 1,
        "failure": None,
        "goal_reached": np.bool_(True),
    }
    cli.write_metrics_json(metrics, tmp_path / "m.json")
    text = (tmp_path / "m.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    back = json.loads(text)
    assert back["rmse"] == {"x_e": None, "y_e": 0.25, "eta1": None}
    assert back["max_abs"]["x_e"] is None
    assert back["list"] == [1.0, None, 3]
    assert back["seed"] == U64 - 1 and back["goal_reached"] is True


IMPULSE = "[[disturbance.impulses]]\ntime = 1.0\nimpulse = [1e300, 0.0, 0.0]\n"


def test_a_run_with_an_absurd_impulse_ends_cleanly_either_way(tmp_path, capsys):
    # Either the core refuses the impulse (a range check) or the run flies and some metrics are
    # NaN: both end with exit code 2 or 0 and no traceback.
    f = tmp_path / "f.toml"
    f.write_text(IMPULSE)
    out = tmp_path / "d"
    code = main(["run", "S", "--scenario-file", str(f), "--out", str(out), "--no-plots"])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    if code == 2:
        assert "impulse" in captured.err
        assert not out.exists()
    else:
        assert code in (0, 1)
        text = (out / "metrics.json").read_text()
        assert "NaN" not in text
        json.loads(text)
        assert "| x_e |" in captured.out


# 3. A failed run writes what it flew.

CRASH = "[[disturbance.impulses]]\ntime = 2.0\nimpulse = [0.0, 0.0, -20.0]\n"


def test_a_failed_run_writes_trace_metrics_and_plots(tmp_path, capsys):
    f = tmp_path / "crash.toml"
    f.write_text(CRASH)
    out = tmp_path / "d"
    # A flight that failed exits 1, as an evaluation with failed episodes does.
    assert main(["run", "S", "--scenario-file", str(f), "--out", str(out)]) == 1
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["failure"] and metrics["duration"] < 16
    rows = (out / "trace.csv").read_text().splitlines()
    assert len(rows) > 100
    assert (out / "trajectory.png").stat().st_size > 1000
    assert "run ended early" in capsys.readouterr().out


def test_a_plot_that_fails_loses_neither_trace_nor_metrics(tmp_path, capsys, monkeypatch):
    import tandemlift.plots

    def broken(*args, **kwargs):
        raise ValueError("no room on the canvas")

    monkeypatch.setattr(tandemlift.plots, "plot_run", broken)
    out = tmp_path / "d"
    assert main(["run", "S", "--out", str(out)]) == 0
    assert (out / "trace.csv").exists() and (out / "metrics.json").exists()
    captured = capsys.readouterr()
    assert "no room on the canvas" in captured.err and "Traceback" not in captured.err
    assert "| x_e |" in captured.out


def test_a_core_error_during_the_run_is_written_as_the_failure(tmp_path, monkeypatch):
    real = _core.BaselineRun

    class Failing:
        """A BaselineRun whose advance raises after a while (an error the core did not turn
        into a failure)."""

        def __init__(self, *args, **kwargs):
            self.inner = real("S", seed=0)

        def __getattr__(self, name):
            return getattr(self.inner, name)

        def advance(self, seconds):
            if self.inner.time > 0.5:
                raise _core.TandemLiftError("internal error in the Rust core: boom")
            self.inner.advance(seconds)

    monkeypatch.setattr(cli._core, "BaselineRun", Failing)
    out = tmp_path / "d"
    assert main(["run", "S", "--out", str(out), "--no-plots"]) == 1
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["failure"].startswith("error: ") and "boom" in metrics["failure"]
    assert len((out / "trace.csv").read_text().splitlines()) > 10


# 5. Ctrl-C.


def _next_line(q: queue.Queue, timeout: float) -> str | None:
    """The next line of ``q``, ``None`` at the end of the stream, ``""`` if none came within
    ``timeout`` s (a line read from a stream is never empty)."""
    try:
        return q.get(timeout=timeout)
    except queue.Empty:
        return ""


def _wait_for(q: queue.Queue, pattern: str, timeout: float) -> str:
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        line = _next_line(q, timeout=0.1)
        if line is None:
            break
        if line:
            seen.append(line)
            if re.search(pattern, line):
                return line
    raise AssertionError(f"no line matching {pattern!r} within {timeout} s: {seen}")


def _interrupt(argv: list[str], ready: str, cwd: Path) -> tuple[int, float, str]:
    """Starts the CLI, waits for a stderr line matching ``ready``, sends SIGINT; returns the
    exit code, the seconds from the signal to the exit, and the rest of stderr."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "tandemlift.cli", *argv],
        cwd=cwd,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        q = line_queue(proc.stderr)
        _wait_for(q, ready, timeout=60)
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=20)
        elapsed = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    rest = []
    while line := _next_line(q, timeout=2):
        rest.append(line)
    return code, elapsed, "".join(rest)


def test_ctrl_c_stops_a_run_writes_what_it_flew_and_exits_130(tmp_path):
    code, elapsed, err = _interrupt(
        ["run", "figure8", "--out", "d", "--no-plots"], r"figure8 seed 0 \[", tmp_path
    )
    assert code == 130, err
    assert elapsed < 1.5, elapsed
    assert "Traceback" not in err
    metrics = json.loads((tmp_path / "d" / "metrics.json").read_text())
    m = re.fullmatch(r"interrupted \(SIGINT\) at t = (\d+\.\d+) s", metrics["failure"])
    assert m, metrics["failure"]
    t = float(m.group(1))
    assert 0 < t < 112
    rows = (tmp_path / "d" / "trace.csv").read_text().splitlines()
    assert len(rows) > 1
    assert float(rows[-1].split(",")[0]) == pytest.approx(t, abs=0.02)


def test_ctrl_c_stops_an_evaluation_writes_the_finished_episodes_and_exits_130(tmp_path):
    argv = ["evaluate", "--role", "follower", "--policy", "baseline", "--scenarios", "S"]
    argv += ["--seeds", "200", "--out", "ev"]
    code, elapsed, err = _interrupt(argv, r"^S seed 0 baseline", tmp_path)
    assert code == 130, err
    assert elapsed < 5, elapsed  # the finished episodes' outputs and plots are written
    assert "Traceback" not in err and "interrupted (SIGINT)" in err
    episodes = (tmp_path / "ev" / "episodes.csv").read_text().splitlines()
    assert 2 <= len(episodes) < 201
    assert "Incomplete" in (tmp_path / "ev" / "summary.md").read_text()


# 7. Finite actions beyond float32's range are clipped, not refused.


@pytest.mark.parametrize("kind", ["single", "vector", "sb3"])
def test_finite_float64_actions_beyond_float32_are_clipped(kind):
    def flight(action):
        env = make(kind)
        if kind == "sb3":
            env.seed(4)
            env.reset()
        else:
            env.reset(seed=4)
        out = []
        for _ in range(5):
            out.append(env.step(action)[0])
        env.close()
        return np.array(out)

    n_shape = (2,) if kind == "single" else (2, 2)
    huge = np.broadcast_to(np.array([1e300, -1e39]), n_shape).copy()
    clipped = np.broadcast_to(np.float32([1.0, -1.0]), n_shape).copy()
    assert np.array_equal(flight(huge), flight(clipped))
    assert np.array_equal(flight(huge.astype(np.longdouble) * 1e10), flight(clipped))
    # NaN and inf are still refused, naming the entry (not a finite neighbour).
    env = make(kind)
    env.seed(0) if kind == "sb3" else env.reset(seed=0)
    if kind == "sb3":
        env.reset()
    bad = huge.copy()
    bad.reshape(-1, 2)[-1, 1] = np.nan
    with pytest.raises(ValueError, match=r"\(\d, 1\) is nan"):
        env.step(bad)
    bad.reshape(-1, 2)[-1, 1] = -np.inf
    with pytest.raises(ValueError, match=r"is -inf: actions must be finite"):
        env.step(bad)


# 8. The API's edges.


def test_vector_reset_options_must_be_a_dict_with_known_keys():
    vec = envs.TandemLiftVectorEnv(num_envs=2, **SHORT)
    for bad in ("x", 3, ["reset_mask"]):
        with pytest.raises(TypeError, match="options must be a dict or None"):
            vec.reset(options=bad)
    with pytest.raises(ValueError, match="reset_mask_typo"):
        vec.reset(options={"reset_mask_typo": [True, True]})
    with pytest.raises(ValueError, match="reset_mask"):
        vec.reset(options={"reset_mask": [True]})
    vec.reset(seed=0, options={})
    vec.reset(options={"reset_mask": np.array([True, False])})
    single = gym.make(IDS[0], **SHORT)
    with pytest.raises(TypeError, match="options"):
        single.reset(options="x")
    with pytest.raises(ValueError, match="reset_mask"):
        single.reset(options={"reset_mask": [True]})
    single.reset(options={})


def test_vector_step_before_reset_is_an_error():
    vec = envs.TandemLiftVectorEnv(num_envs=2, **SHORT)
    with pytest.raises(TandemLiftError, match=r"reset\(\)"):
        vec.step(np.zeros((2, 2), np.float32))
    # A masked first reset leaves the other sub-env without an episode.
    vec.reset(seed=0, options={"reset_mask": np.array([True, False])})
    with pytest.raises(TandemLiftError, match=r"\[1\]"):
        vec.step(np.zeros((2, 2), np.float32))
    vec.reset(seed=0)
    vec.step(np.zeros((2, 2), np.float32))
    sb3 = make("sb3")
    with pytest.raises(TandemLiftError, match=r"reset\(\)"):
        sb3.step(np.zeros((2, 2), np.float32))


@pytest.mark.parametrize("kind", ["single", "vector", "sb3"])
def test_every_call_after_close_is_a_clear_error(kind):
    env = make(kind)
    env.seed(0) if kind == "sb3" else env.reset(seed=0)
    if kind == "sb3":
        env.reset()
    env.close()
    env.close()  # idempotent
    calls = [lambda: env.step(zeros(kind)), lambda: env.core if kind != "sb3" else env.reset()]
    calls.append(lambda: env.reset() if kind != "sb3" else env.get_images())
    for call in calls:
        with pytest.raises(RuntimeError, match="closed"):
            call()


def test_the_single_env_takes_only_shape_2_actions():
    env = gym.make(IDS[0], **SHORT)
    env.reset(seed=0)
    for shape in [(1, 2), (2, 1), (1, 1, 2)]:
        with pytest.raises(ValueError, match=r"shape \(2,\)"):
            env.step(np.zeros(shape, np.float32))
    env.step(np.zeros(2, np.float32))
    env.step([0.1, 0.2])
    vec = envs.TandemLiftVectorEnv(num_envs=1, **SHORT)
    vec.reset(seed=0)
    vec.step(np.zeros((1, 2), np.float32))
    with pytest.raises(ValueError, match=r"shape \(1, 2\)"):
        vec.step(np.zeros(2, np.float32))


# 9. Command-line paths and seed lists.


def _run(argv, capsys) -> tuple[int, str]:
    code = main(argv)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err


def test_out_must_be_a_writable_folder_name(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    for out, fragment in [
        ("", "empty name"),
        ("   ", "empty name"),
        (str(a_file), "not a folder"),
        (str(a_file / "below"), "not a folder"),
    ]:
        for cmd in (["run", "S"], ["evaluate", "--role", "leader", "--policy", "baseline"]):
            code, err = _run([*cmd, "--out", out], capsys)
            assert code == 2 and "--out" in err and fragment in err, (out, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]
    # A folder that cannot be made (as root, permissions do not stop us: /proc does).
    code, err = _run(["run", "S", "--out", "/proc/tandemlift-test/out", "--no-plots"], capsys)
    assert code == 2 and "cannot create the output folder" in err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_out_under_a_read_only_folder_is_refused(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o500)
    code, err = _run(["run", "S", "--out", str(ro / "d")], capsys)
    assert code == 2 and "not writable" in err


def test_the_scenario_is_checked_before_the_folder_is_made(tmp_path, capsys):
    out = tmp_path / "never"
    assert _run(["run", "figure9", "--out", str(out)], capsys)[0] == 2
    missing = tmp_path / "missing.toml"
    assert _run(["run", "S", "--scenario-file", str(missing), "--out", str(out)], capsys)[0] == 2
    assert _run(["run", "S", "--gains", "fast", "--out", str(out)], capsys)[0] == 2
    assert not out.exists()


@pytest.mark.parametrize("text", ["-5", "5--3", "1,-2", "x", "", "9-3", "0", "1,,2", "2.5", "²"])
def test_a_bad_seed_list_says_what_a_seed_list_is(text, capsys):
    argv = ["evaluate", "--role", "leader", "--policy", "baseline", "--out", "x"]
    code, err = _run([*argv, f"--seeds={text}"], capsys)
    assert code == 2
    assert "a seed list is N" in err and "invalid literal" not in err


def test_seed_lists_cover_u64_and_are_bounded():
    assert cli.parse_seeds("3") == [0, 1, 2]
    assert cli.parse_seeds(" 5-7 ") == [5, 6, 7]
    assert cli.parse_seeds("1,4,7") == [1, 4, 7]
    assert cli.parse_seeds(f"{U64 - 2}-{U64 - 1}") == [U64 - 2, U64 - 1]
    for bad in (str(U64 * 10), f"0,{U64}", "10000000000000000000000000"):
        with pytest.raises(argparse.ArgumentTypeError, match="seed list"):
            cli.parse_seeds(bad)


def test_main_returns_usage_errors_as_exit_code_2(capsys):
    assert main(["run"]) == 2
    assert main(["fly"]) == 2
    assert main(["--help"]) == 0
    assert math.isfinite(cli.CHUNK_SECONDS) and cli.CHUNK_SECONDS <= 0.25
