"""Frame times of the env's two ``rgb_array`` views, and of the replay page, in one run.

``render_view="top"`` (numpy, :mod:`tandemlift.render`) and ``render_view="3d"`` (matplotlib's
mplot3d, :mod:`tandemlift.render3d`) render the same follower env on ``figure8`` flown by the
baseline; only ``render()`` is timed (the steps between frames are not), alternately, ``--trials``
times each, and the ratio of the medians (3-D / top-down) is reported.

With ``--page`` it also writes the replay page of a full ``figure8`` run (``tandemlift view``),
reports its size, and times the page's frame in headless Chromium (:mod:`tandemlift.view.browser`):
the script's part (interpolating every body at a new time, the instance matrices, the plot
cursors, issuing the draw calls) and the whole frame with its rasterising, which that browser
does on the CPU (SwiftShader, antialiased), far slower than any laptop's GPU; and one frame's
draw calls and triangles.
Run: ``python benchmarks/render_frames.py [--frames 40] [--trials 3] [--page]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import gymnasium as gym

from tandemlift.envs import baseline_policy
from tandemlift.roles import ENV_IDS


def frame_seconds(view: str, frames: int, steps_between: int = 10) -> float:
    """Mean seconds of one ``render()`` of ``view`` over ``frames`` frames of a flight."""
    env = gym.make(
        ENV_IDS["follower"], render_mode="rgb_array", render_view=view, scenario="figure8"
    )
    try:
        obs, _ = env.reset(seed=0)
        act = baseline_policy(env)
        env.render()  # the first frame builds the view (figure, limits)
        total = 0.0
        for _ in range(frames):
            for _ in range(steps_between):
                obs, *_ = env.step(act(obs))
            start = time.perf_counter()
            env.render()
            total += time.perf_counter() - start
        return total / frames
    finally:
        env.close()


def page_numbers(frames: int) -> dict:
    """Size of the figure-8 replay page and its frame time in headless Chromium."""
    from tandemlift.cli import main
    from tandemlift.view import browser

    why = browser.missing()
    if why is not None:
        return {"page": f"not measured: {why}"}
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "figure8"
        main(["run", "figure8", "--out", str(run), "--seed", "0", "--no-plots"])
        page = Path(tmp) / "figure8.html"
        main(["view", str(run), "--out", str(page)])
        with browser.Browser() as b:
            b.open(page)
            b.js("window.tandemlift.timeFrames(20);")  # warm-up: shaders, JIT
            timed = [b.js("return window.tandemlift.timeFrames(arguments[0]);", frames)]
            timed.append(b.js("return window.tandemlift.timeFrames(arguments[0]);", frames))
            size = b.js(
                "const c = document.querySelector('#scene canvas'); return [c.width, c.height];"
            )
        best = min(timed, key=lambda t: t["ms"])
        return {
            "page_bytes": page.stat().st_size,
            "trace_csv_bytes": (run / "trace.csv").stat().st_size,
            "page_frame_ms_swiftshader": best["ms"],
            "page_script_ms": best["scriptMs"],
            "page_draw_calls": best["calls"],
            "page_triangles": best["triangles"],
            "page_canvas": size,
        }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=40)
    p.add_argument("--trials", type=int, default=3)
    p.add_argument("--page", action="store_true", help="also the replay page (needs chromium)")
    a = p.parse_args()
    top, three = [], []
    for _ in range(a.trials):
        top.append(frame_seconds("top", a.frames))
        three.append(frame_seconds("3d", a.frames))
    out = {
        "top_ms": 1e3 * statistics.median(top),
        "3d_ms": 1e3 * statistics.median(three),
        "ratio_3d_over_top": statistics.median(three) / statistics.median(top),
    }
    if a.page:
        out.update(page_numbers(200))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
