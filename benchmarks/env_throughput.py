"""Env-steps per second of the native vector env from Python, with random actions.

For 1, 16, 64 and 256 sub-envs and each ``action_repeat`` given, reports env-steps/s and the
share of wall time spent outside the Rust batch call (Python validation, copies, info dicts).
Each figure is the median of ``--trials`` measurements. Because the machines are shared, each row
also gives its rate as a ratio to the 1-env rate of the same ``action_repeat``, measured in the
same run: that ratio is the batch's scaling and is steadier than the absolute rate.
With ``--worlds shared per_env`` every row is measured with the sub-envs' plants in shared Rapier
worlds (the default) and with one world per sub-env, alternately, and the last column gives
shared over per-env.
Run: ``python benchmarks/env_throughput.py [--seconds 2] [--repeats 1 5] [--trials 3]
[--worlds shared per_env]``; set ``RAYON_NUM_THREADS`` to pin the thread count.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import gymnasium as gym
import numpy as np

import tandemlift  # noqa: F401  (registers the ids)


def measure(
    num_envs: int, repeat: int, seconds: float, worlds: str = "shared"
) -> tuple[float, float, float]:
    vec = gym.make_vec(
        "TandemLift/Leader-v0",
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        scenario="random",
        action_repeat=repeat,
        worlds=worlds,
    )
    vec.reset(seed=0)
    core = vec.unwrapped.core
    rust = 0.0
    original = core.step

    def timed(*args):
        nonlocal rust
        t = time.perf_counter()
        out = original(*args)
        rust += time.perf_counter() - t
        return out

    vec.unwrapped._batch.core = _Timed(core, timed)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (64, num_envs, 2)).astype(np.float32)
    steps = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        vec.step(acts[steps % 64])
        steps += 1
    wall = time.perf_counter() - start
    vec.close()
    return steps * num_envs / wall, 1.0 - rust / wall, wall / steps


class _Timed:
    """Forwards to the Rust batch, timing its ``step``."""

    def __init__(self, core, step):
        self._core = core
        self.step = step

    def __getattr__(self, name):
        return getattr(self._core, name)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="wall time per measurement")
    ap.add_argument("--repeats", type=int, nargs="+", default=[1, 5], help="action_repeat values")
    ap.add_argument("--envs", type=int, nargs="+", default=[1, 16, 64, 256])
    ap.add_argument("--trials", type=int, default=3, help="measurements per row (median)")
    ap.add_argument(
        "--worlds",
        nargs="+",
        default=["shared"],
        choices=["shared", "per_env"],
        help="plant layouts to measure, alternately (the first is the rows' own)",
    )
    args = ap.parse_args()
    threads = os.environ.get("RAYON_NUM_THREADS", f"default ({os.cpu_count()} cores)")
    print(f"TandemLift/Leader-v0, scenario=random, rayon threads: {threads}")
    compare = len(args.worlds) > 1
    print(
        f"{'worlds':>8} {'envs':>6} {'periods/step':>12} {'env-steps/s':>12} {'sim-s/s':>9} "
        f"{'ms/batch':>9} {'outside Rust':>13} {'x 1-env':>8}"
        + (f" {args.worlds[0] + '/' + args.worlds[1]:>15}" if compare else "")
    )
    for repeat in args.repeats:
        single: dict[str, float] = {}
        for n in sorted(set(args.envs) | {1}):
            trials: dict[str, list] = {w: [] for w in args.worlds}
            for _ in range(args.trials):
                for w in args.worlds:
                    trials[w].append(measure(n, repeat, args.seconds, w))
            rates = {}
            for w in args.worlds:
                rate, outside, per_batch = (
                    statistics.median(t[i] for t in trials[w]) for i in range(3)
                )
                rates[w] = rate
                if n == 1:
                    single[w] = rate
                if n not in args.envs:
                    continue
                ratio = (
                    f" {rates[args.worlds[0]] / rates[w]:>15.2f}"
                    if compare and w == args.worlds[-1]
                    else ""
                )
                print(
                    f"{w:>8} {n:>6} {repeat:>12} {rate:>12.0f} {rate * 0.01 * repeat:>9.1f} "
                    f"{per_batch * 1e3:>9.3f} {outside * 100:>12.1f}% {rate / single[w]:>8.2f}"
                    + ratio
                )


if __name__ == "__main__":
    main()
