"""Env-steps per second of the native vector env from Python, with random actions.

For 1, 16, 64 and 256 sub-envs and each ``action_repeat`` given, reports env-steps/s and the
share of wall time spent outside the Rust batch call (Python validation, copies, info dicts).
Each figure is the median of ``--trials`` measurements. Because the machines are shared, each row
also gives its rate as a ratio to the 1-env rate of the same ``action_repeat``, measured in the
same run: that ratio is the batch's scaling and is steadier than the absolute rate.
Run: ``python benchmarks/env_throughput.py [--seconds 2] [--repeats 1 5] [--trials 3]``; set
``RAYON_NUM_THREADS`` to pin the thread count.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import gymnasium as gym
import numpy as np

import tandemlift  # noqa: F401  (registers the ids)


def measure(num_envs: int, repeat: int, seconds: float) -> tuple[float, float, float]:
    vec = gym.make_vec(
        "TandemLift/Leader-v0",
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        scenario="random",
        action_repeat=repeat,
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
    args = ap.parse_args()
    threads = os.environ.get("RAYON_NUM_THREADS", f"default ({os.cpu_count()} cores)")
    print(f"TandemLift/Leader-v0, scenario=random, rayon threads: {threads}")
    print(
        f"{'envs':>6} {'periods/step':>12} {'env-steps/s':>12} {'sim-s/s':>9} "
        f"{'ms/batch':>9} {'outside Rust':>13} {'x 1-env':>8}"
    )
    for repeat in args.repeats:
        single = None
        for n in sorted(set(args.envs) | {1}):
            trials = [measure(n, repeat, args.seconds) for _ in range(args.trials)]
            rate, outside, per_batch = (statistics.median(t[i] for t in trials) for i in range(3))
            single = rate if n == 1 else single
            if n not in args.envs:
                continue
            print(
                f"{n:>6} {repeat:>12} {rate:>12.0f} {rate * 0.01 * repeat:>9.1f} "
                f"{per_batch * 1e3:>9.3f} {outside * 100:>12.1f}% {rate / single:>8.2f}"
            )


if __name__ == "__main__":
    main()
