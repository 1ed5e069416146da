"""The replay page: runs packed into one self-contained HTML file.

The page is ``template.html`` with two things put in: the runs as JSON (``<script
type="application/json">``) and the page's script, ``assets/viewer.js``, which is three.js and
the viewer's own code (``web/src/``) bundled by esbuild (``scripts/bootstrap.sh`` builds it from
the npm packages pinned in ``web/package-lock.json``). Nothing is loaded from anywhere else, and
the page's Content-Security-Policy forbids it, so the file opens offline from ``file://``.

Each run's trace goes in at full rate, the columns the page uses (:data:`runs.REQUIRED`) as
float32, byte-shuffled and deflated (the browser inflates them with its own
``DecompressionStream``): the plots draw from every sample; only the 3-D lines (reference path,
trail) are decimated, to at most 4000 vertices each.
"""

from __future__ import annotations

import base64
import html
import json
import zlib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from tandemlift.run_files import json_safe
from tandemlift.view.runs import REQUIRED, Run

#: The hummingbird's arm [m] (env/src/params.rs); the trace does not carry the plant's geometry,
#: so a scenario file that changes ``arm_length`` is drawn with this one.
ARM_LENGTH = 0.17
#: Drawn rotor radius [m] (the hummingbird's 8-inch propellers).
ROTOR_RADIUS = 0.1
#: Height [m] the 2-D obstacles of a planning map are drawn with.
OBSTACLE_HEIGHT = 2.5


class AssetsMissing(RuntimeError):
    """The bundled page script is not built (``scripts/bootstrap.sh`` builds it)."""


def _asset(name: str) -> str:
    path = resources.files("tandemlift.view").joinpath(name)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise AssetsMissing(
            f"the replay page's script {name} is not built: run scripts/bootstrap.sh "
            "(it needs node and npm)"
        ) from None


def pack_columns(trace: dict[str, np.ndarray], names: tuple[str, ...]) -> dict[str, Any]:
    """``names`` of ``trace`` as float32, each column byte-shuffled (its first bytes, then its
    second bytes, ...: smooth signals share their high bytes), concatenated, deflated, base64."""
    n = len(trace["t"])
    cols = np.stack([np.asarray(trace[k], dtype="<f4") for k in names])
    shuffled = cols.view(np.uint8).reshape(len(names), n, 4).transpose(0, 2, 1)
    blob = zlib.compress(np.ascontiguousarray(shuffled).tobytes(), 9)
    return {"n": n, "columns": list(names), "blob": base64.b64encode(blob).decode("ascii")}


def _cable_length(trace: dict[str, np.ndarray], uav: str, end: str) -> float:
    """A cable's length: its longest taut span (a rope joint is taut at exactly its length)."""
    span = np.sqrt(
        (trace[f"x_{uav}"] - trace[f"{end}_x"]) ** 2
        + (trace[f"y_{uav}"] - trace[f"{end}_y"]) ** 2
        + (trace[f"z_{uav}"] - trace[f"z_{end}"]) ** 2
    )
    taut = trace[f"tension_{uav}"] > 0
    pick = span[taut] if taut.any() else span
    pick = pick[np.isfinite(pick)]
    return float(pick.max()) if len(pick) else 0.0


def geometry(trace: dict[str, np.ndarray]) -> dict[str, float]:
    """What the page draws the bodies with, derived from the trace where it can be."""
    tensions = np.concatenate([trace["tension_L"], trace["tension_F"]])
    tensions = tensions[np.isfinite(tensions) & (tensions > 0)]
    z = trace["z_c2"][np.isfinite(trace["z_c2"])]
    return {
        "arm_length": ARM_LENGTH,
        "rotor_radius": ROTOR_RADIUS,
        "cable_leader": _cable_length(trace, "L", "c1"),
        "cable_follower": _cable_length(trace, "F", "c2"),
        # Tension colours run from 0 to twice the run's typical pull (mid-scale).
        "tension_scale": 2.0 * float(np.median(tensions)) if len(tensions) else 1.0,
        # The reference is planar: it is drawn at c2's typical height.
        "reference_height": float(np.median(z)) if len(z) else 0.0,
    }


def _cells(occupancy: list[str], resolution: float, origin, popups: list[dict]) -> list:
    """The map's occupied cells that are not a popup's (the popups are drawn on their own, from
    their time on) as boxes ``[x0, y0, x1, y1]``: runs along each row, and a run continued by
    the same run on the rows above as one box."""
    ox, oy = float(origin[0]), float(origin[1])

    def occupied(r: int, c: int) -> bool:
        x, y = ox + (c + 0.5) * resolution, oy + (r + 0.5) * resolution
        in_popup = any(
            p["min"][0] <= x <= p["max"][0] and p["min"][1] <= y <= p["max"][1] for p in popups
        )
        return occupancy[r][c] == "1" and not in_popup

    open_boxes: dict[tuple[int, int], list[float]] = {}
    boxes: list[list[float]] = []
    for r, row in enumerate(occupancy):
        runs = []
        c = 0
        while c < len(row):
            if not occupied(r, c):
                c += 1
                continue
            start = c
            while c < len(row) and occupied(r, c):
                c += 1
            runs.append((start, c))
        still_open = {}
        for run in runs:
            box = open_boxes.get(run)
            if box is None:
                box = [ox + run[0] * resolution, oy + r * resolution, ox + run[1] * resolution, 0.0]
                boxes.append(box)
            box[3] = oy + (r + 1) * resolution
            still_open[run] = box
        open_boxes = still_open
    return boxes


def pack_world(world: dict[str, Any]) -> dict[str, Any]:
    """A ``world.json`` as the page draws it: static obstacle boxes, popups, plans (each plan's
    minimum-snap reference, t x y), start, goal."""
    return {
        "cells": _cells(world["occupancy"], world["resolution"], world["origin"], world["popups"]),
        "height": OBSTACLE_HEIGHT,
        "popups": world["popups"],
        "plans": [{"t": p["t"], "reference": p["reference"]} for p in world["plans"]],
        "start": world["start"],
        "goal": world["goal"],
        "goal_tolerance": world.get("goal_tolerance", 0.0),
    }


def pack_run(run: Run, label: str) -> dict[str, Any]:
    """One run as the page's JSON holds it."""
    return {
        "label": label,
        "metrics": json_safe(run.metrics),
        "geometry": geometry(run.trace),
        "trace": pack_columns(run.trace, REQUIRED),
        "world": pack_world(run.world) if run.world else None,
    }


def page_html(runs: list[Run], labels: list[str], title: str) -> str:
    """The whole replay page of ``runs`` (the first drawn solid, the others ghosted)."""
    payload = {
        "title": title,
        "runs": [pack_run(r, lab) for r, lab in zip(runs, labels, strict=True)],
    }
    data = json.dumps(payload, allow_nan=False, separators=(",", ":"))
    # Neither may close its <script> element early.
    data = data.replace("</", "<\\/").replace("<!--", "<\\u0021--")
    script = _asset("assets/viewer.js")
    if "</script" in script.lower() or "<!--" in script:
        raise AssetsMissing("assets/viewer.js holds '</script' or '<!--': it cannot be inlined")
    template = _asset("template.html").replace(
        "<title>TandemLift replay</title>", f"<title>{html.escape(title)}</title>"
    )
    head, rest = template.split("/*TL_DATA*/")
    middle, tail = rest.split("/*TL_SCRIPT*/")
    return "".join((head, data, middle, script, tail))


def write_page(runs: list[Run], labels: list[str], title: str, out: Path) -> int:
    """Writes the page to ``out``; returns its size in bytes."""
    text = page_html(runs, labels, title)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    return len(text.encode("utf-8"))
