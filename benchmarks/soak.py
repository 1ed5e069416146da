"""Soak test (a benchmark, not a test): does memory grow over millions of env-steps with resets?

Steps a native vector env (default 64 sub-envs, ``action_repeat=1``, ``scenario="random"`` so
every reset draws a new payload, reference and disturbance row) with random actions and short
episodes (``--episode-seconds``, default 0.5 s = 50 steps, so autoresets are frequent), plus an
explicit ``reset(seed=...)`` of the whole batch (a list of seeds) every ``--reset-every`` batch
steps. Prints the resident set size (``VmRSS`` of /proc/self/status; ``ru_maxrss`` where there is
no /proc) every ``--report-every`` env-steps, then the growth after warm-up (the first
``--warmup`` share of the steps): the bar is under 10 MB (exit code 1 above it).

Run: ``python benchmarks/soak.py`` (1e7 env-steps, about 10 minutes on 2 cores) or
``python benchmarks/soak.py --steps 2e5`` for a short try.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time

import gymnasium as gym
import numpy as np

import tandemlift  # noqa: F401  (registers the ids)

BAR_MB = 10.0


def rss_mb() -> float:
    """The process's resident set size now [MB] (its peak where /proc is missing)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024.0 * 1024.0) if sys.platform == "darwin" else peak / 1024.0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=float, default=1e7, help="env-steps in all (default 1e7)")
    p.add_argument("--envs", type=int, default=64, help="sub-envs (default 64)")
    p.add_argument("--episode-seconds", type=float, default=0.5, help="episode length [s]")
    p.add_argument("--scenario", default="random", help="scenario (default random)")
    p.add_argument("--report-every", type=float, default=None, help="env-steps per RSS line")
    p.add_argument("--reset-every", type=int, default=1000, help="batch steps per full reset")
    p.add_argument("--warmup", type=float, default=0.1, help="share of steps for warm-up")
    args = p.parse_args(argv)
    total = int(args.steps)
    n = args.envs
    batches = max(1, total // n)
    report = int(args.report_every or max(n, total // 20))
    vec = gym.make_vec(
        "TandemLift/Leader-v0",
        num_envs=n,
        vectorization_mode="vector_entry_point",
        scenario=args.scenario,
        action_repeat=1,
        max_episode_seconds=args.episode_seconds,
    )
    rng = np.random.default_rng(0)
    vec.reset(seed=0)
    warm_at = int(batches * args.warmup)
    print(f"soak: {batches * n:,} env-steps, {n} envs, episodes of {args.episode_seconds} s")
    print(f"{'env-steps':>12} {'RSS MB':>9} {'episodes':>9} {'wall s':>8}")
    start = time.perf_counter()
    episodes = 0
    base = None
    peak_after = 0.0
    next_report = 0
    for k in range(batches):
        if k and k % args.reset_every == 0:
            vec.reset(seed=[int(s) for s in rng.integers(0, 2**63, n)])
        _, _, term, trunc, infos = vec.step(rng.uniform(-1, 1, (n, 2)).astype(np.float32))
        episodes += int(np.count_nonzero(term | trunc))
        done_steps = (k + 1) * n
        if k + 1 == warm_at or (warm_at == 0 and k == 0):
            base = rss_mb()
        if done_steps >= next_report or k + 1 == batches:
            wall = time.perf_counter() - start
            now = rss_mb()
            if base is not None:
                peak_after = max(peak_after, now)
            print(f"{done_steps:>12,} {now:>9.1f} {episodes:>9,} {wall:>8.1f}", flush=True)
            next_report += report
    end = rss_mb()  # before close(): the batch's own memory counts
    peak_after = max(peak_after, end)
    vec.close()
    wall = time.perf_counter() - start
    growth = end - (base if base is not None else end)
    print(
        f"soak: {batches * n:,} env-steps ({batches * n / wall:,.0f}/s), {episodes:,} episodes; "
        f"RSS after warm-up {base:.1f} MB, at the end {end:.1f} MB (peak {peak_after:.1f} MB): "
        f"growth {growth:+.1f} MB (bar: under {BAR_MB:.0f} MB) -> "
        + ("PASS" if growth < BAR_MB else "FAIL")
    )
    return 0 if growth < BAR_MB else 1


if __name__ == "__main__":
    sys.exit(main())
