"""Run folders: what ``tandemlift view`` reads and what :func:`save_run` writes.

A run folder holds ``trace.csv`` (the Rust trace, one row per outer period, ``tandemlift run``'s
format), ``metrics.json`` (the run's metrics and failure reason) and, for a planning scenario,
``world.json`` (:func:`world_json`: the obstacle map, the popups and every plan). ``tandemlift
run``, ``tandemlift evaluate --replay`` and :func:`save_run` (for an env made with
``record_trace=True``) write them. :func:`load_run` reads one back, checking everything a replay
needs, and raises :class:`RunFolderError` with one line naming the file and the problem.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tandemlift.run_files import json_safe, write_metrics_json, write_trace_csv

#: Columns a replay needs: bodies (positions, attitudes, rotor speeds), the bar's ends, cables,
#: reference, force commands and the plotted signals. The pose columns are the last of the Rust
#: trace row (``trace_row!`` in tasks/src/trace.rs); a trace written before they existed lacks them.
REQUIRED = (
    "t",
    "ref_x",
    "ref_y",
    "c2_x",
    "c2_y",
    "z_c2",
    "c1_x",
    "c1_y",
    "z_c1",
    *(f"{a}_{s}" for s in "LF" for a in ("x", "y", "z", "qw", "qx", "qy", "qz")),
    *(f"rotor{k}_{s}" for s in "LF" for k in range(4)),
    "tension_L",
    "tension_F",
    "theta",
    "FL_x_des",
    "FL_y_des",
    "FF_x_cmd",
    "FF_y_cmd",
    "x_e",
    "y_e",
    "theta_e",
    "eta1",
    "eta2",
    "FF_x_hat",
    "FF_y_hat",
    "FF_x",
    "FF_y",
    "trigger",
)


class RunFolderError(ValueError):
    """A folder that is not a readable run: the message is one line naming the file and why."""


@dataclass
class Run:
    """One run read from its folder."""

    folder: Path
    trace: dict[str, np.ndarray]
    metrics: dict[str, Any]
    world: dict[str, Any] | None


def world_json(world: dict[str, Any]) -> dict[str, Any]:
    """A planning run's world (``BaselineRun.world()`` / ``NativeVecEnv.world(i)``) as the plain
    JSON ``world.json`` holds: the occupancy grid as rows of 0/1 strings (row 0 the lowest y)."""
    grid = np.asarray(world["occupancy"], dtype=np.uint8)
    out = {k: v for k, v in world.items() if k != "occupancy"}
    out["occupancy"] = ["".join("1" if c else "0" for c in row) for row in grid]
    return json_safe(out)


def write_world_json(world: dict[str, Any], path: Path) -> None:
    """Writes ``world.json`` (:func:`world_json`)."""
    path.write_text(json.dumps(world_json(world), allow_nan=False) + "\n")


def save_run(
    folder: Path | str,
    trace: dict[str, np.ndarray],
    metrics: dict[str, Any],
    world: dict[str, Any] | None = None,
) -> Path:
    """Writes a run folder (``trace.csv``, ``metrics.json``, ``world.json`` when ``world``) that
    ``tandemlift view`` reads, e.g. from an env made with ``record_trace=True``:
    ``save_run(dir, env.unwrapped.trace(), env.unwrapped.metrics())``."""
    folder = Path(folder)
    if not trace or not len(next(iter(trace.values()))):
        raise RunFolderError("the trace is empty: make the env with record_trace=True and step it")
    folder.mkdir(parents=True, exist_ok=True)
    write_trace_csv(trace, folder / "trace.csv")
    write_metrics_json(metrics, folder / "metrics.json")
    if world is not None:
        write_world_json(world, folder / "world.json")
    return folder


def _read_trace(path: Path) -> dict[str, np.ndarray]:
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise RunFolderError(f"{path}: cannot read it ({exc})") from None
    if not lines or not lines[0].strip():
        raise RunFolderError(f"{path}: empty (no header line)")
    names = [n.strip() for n in lines[0].split(",")]
    if "t" not in names:
        raise RunFolderError(f"{path}: the header has no column t; is it a TandemLift trace?")
    missing = [n for n in REQUIRED if n not in names]
    if missing:
        shown = ", ".join(missing[:6]) + (", ..." if len(missing) > 6 else "")
        raise RunFolderError(
            f"{path}: no column {shown} (a trace from an older tandemlift: run it again)"
        )
    rows = [ln for ln in lines[1:] if ln.strip()]
    if not rows:
        raise RunFolderError(f"{path}: no rows after the header")
    width = len(names)
    for k, ln in enumerate(rows):
        if ln.count(",") != width - 1:
            n = ln.count(",") + 1
            raise RunFolderError(
                f"{path}: line {k + 2} has {n} values, the header {width} (truncated file?)"
            )
    try:
        data = np.loadtxt(rows, delimiter=",", dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise RunFolderError(f"{path}: a value is not a number ({exc})") from None
    t = data[:, names.index("t")]
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise RunFolderError(f"{path}: column t is not finite and increasing")
    return {n: data[:, i] for i, n in enumerate(names)}


def _read_json(path: Path) -> dict[str, Any]:
    try:
        value = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunFolderError(f"{path}: not readable JSON ({exc})") from None
    if not isinstance(value, dict):
        raise RunFolderError(f"{path}: expected a JSON object")
    return value


def load_run(folder: Path | str) -> Run:
    """Reads and checks a run folder; :class:`RunFolderError` (one line) if it is not one."""
    folder = Path(folder)
    if not folder.exists():
        raise RunFolderError(f"{folder}: no such folder")
    if not folder.is_dir():
        raise RunFolderError(f"{folder}: not a folder (give the run's folder, not a file in it)")
    trace_path = folder / "trace.csv"
    if not trace_path.is_file():
        raise RunFolderError(
            f"{folder}: no trace.csv, so no run here (tandemlift run, evaluate --replay or "
            "tandemlift.view.save_run write run folders)"
        )
    trace = _read_trace(trace_path)
    metrics_path = folder / "metrics.json"
    metrics = _read_json(metrics_path) if metrics_path.is_file() else {}
    duration = metrics.get("duration")
    end = float(trace["t"][-1])
    # The last row is one outer period before the end; a trace cut at a line break ends early.
    if isinstance(duration, (int, float)) and end < duration - 0.5:
        raise RunFolderError(
            f"{trace_path}: ends at t = {end:.2f} s, but metrics.json says the run lasted "
            f"{duration:.2f} s (truncated file?)"
        )
    world = None
    if (folder / "world.json").is_file():
        world = _read_json(folder / "world.json")
        for key in ("occupancy", "resolution", "origin", "popups", "plans", "start", "goal"):
            if key not in world:
                raise RunFolderError(f"{folder / 'world.json'}: no key {key!r}")
    return Run(folder, trace, metrics, world)
