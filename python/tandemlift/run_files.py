"""The files of a run folder as ``tandemlift run`` writes them: ``trace.csv`` (written as the
run goes, or whole), ``metrics.json`` (strict JSON) and, for a World with a link, ``link.csv``.
:mod:`tandemlift.cli` and :mod:`tandemlift.view` both write and read them through here."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np


def json_safe(value: Any) -> Any:
    """``value`` with every NaN or infinite float replaced by None (JSON ``null``), numpy
    scalars and arrays as Python numbers and lists: what ``metrics.json`` holds."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_safe(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def write_metrics_json(metrics: dict, path: Path) -> None:
    """``metrics`` as JSON, NaN and inf written as ``null`` (strict JSON, never ``NaN``)."""
    text = json.dumps(json_safe(metrics), indent=2, sort_keys=True, allow_nan=False)
    path.write_text(text + "\n")


class TraceWriter:
    """``trace.csv`` written as the run goes: the rows the run hands over (``take_trace``) are
    appended chunk by chunk, so that a long run's memory stays flat. A header of the column
    names, then one line a row, each value ``%.9g`` (``nan`` for NaN): the same bytes whatever the
    chunks."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._file = None

    def append(self, trace: dict[str, np.ndarray]) -> None:
        names = list(trace.keys())
        if self._file is None:
            self._file = open(self.path, "w")  # noqa: SIM115 (closed in close())
            self._file.write(",".join(names) + "\n")
        n = len(trace[names[0]]) if names else 0
        if n:
            data = np.column_stack([np.asarray(trace[k], dtype=float) for k in names])
            np.savetxt(self._file, data, delimiter=",", fmt="%.9g")

    def close(self) -> None:
        if self._file is not None:
            self._file.close()


def write_trace_csv(trace: dict[str, np.ndarray], path: Path) -> None:
    """A whole trace as ``trace.csv`` (the bytes :class:`TraceWriter` writes in chunks)."""
    writer = TraceWriter(path)
    try:
        writer.append(trace)
    finally:
        writer.close()


def read_trace_csv(path: Path) -> dict[str, np.ndarray]:
    """A ``trace.csv`` read back as columns (for the plots of a run written as it went)."""
    with open(path) as f:
        names = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.size == 0:
        data = np.zeros((0, len(names)))
    return {n: data[:, k] for k, n in enumerate(names)}


def write_link_csv(link: dict[str, Any], path: Path) -> None:
    """``link.csv``: one row per message the link carried or lost (``BaselineRun.link()``), with
    the sender, the times it was sent and delivered [s] (empty: dropped, or still in flight when
    the run ended) and the same in outer periods."""
    period = float(link["period"])
    names = ("leader", "follower")
    with path.open("w", encoding="utf-8") as f:
        f.write("from,sent_t,delivered_t,sent_period,delivered_period\n")
        for who, sent, got in zip(
            link["from"].tolist(),
            link["sent_period"].tolist(),
            link["delivered_period"].tolist(),
            strict=True,
        ):
            got_t = "" if got < 0 else f"{got * period:.6f}"
            got_k = "" if got < 0 else str(got)
            f.write(f"{names[who]},{sent * period:.6f},{got_t},{sent},{got_k}\n")
