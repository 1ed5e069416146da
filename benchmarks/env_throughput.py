"""Env-steps per second of the native vector env from Python, with random actions.

For 1, 16, 64 and 256 sub-envs and each ``action_repeat`` given, reports env-steps/s and the
share of wall time spent outside the Rust batch call (Python validation, copies, info dicts).
Each figure is the median of ``--trials`` measurements. Because the machines are shared, each row
also gives its rate as a ratio to the 1-env rate of the same ``action_repeat``, measured in the
same run: that ratio is the batch's scaling and is steadier than the absolute rate.
With ``--worlds shared per_env`` every row is measured with the sub-envs' plants in shared Rapier
worlds (the default) and with one world per sub-env, and the last column gives shared over
per-env: the median of the trials' ratios, and their range. Both layouts are built once per row
and stepped in turns of ``--slice`` seconds (the order reversed every round), so that within a
trial both see the same load from other processes.
Run: ``python benchmarks/env_throughput.py [--seconds 2] [--repeats 1 5] [--trials 3]
[--worlds shared per_env] [--slice 0.25]``; set ``RAYON_NUM_THREADS`` to pin the thread count.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

import tandemlift  # noqa: F401  (registers the ids)


class Arm:
    """One vector env stepped in turns; its rate is accumulated between :meth:`take` calls.

    ``step(k)`` steps the env with the ``k``-th of its prepared actions; ``rust`` (optional)
    returns the seconds spent so far inside the Rust batch call.
    """

    def __init__(
        self,
        num_envs: int,
        step: Callable[[int], object],
        close: Callable[[], None],
        rust: Callable[[], float] | None = None,
    ):
        self.num_envs = num_envs
        self._step, self._close, self._rust = step, close, rust
        self._k = 0
        self._steps = 0
        self._wall = 0.0
        self._rust_start = rust() if rust else 0.0

    def run(self, seconds: float) -> None:
        """Steps for `seconds` of wall time (at least one step)."""
        start = time.perf_counter()
        while True:
            self._step(self._k % 64)
            self._k += 1
            self._steps += 1
            if time.perf_counter() - start >= seconds:
                break
        self._wall += time.perf_counter() - start

    def take(self) -> tuple[float, float, float]:
        """(env-steps/s, share of wall time outside Rust, seconds per batch step) since the
        last call, and starts counting afresh."""
        rust = self._rust() if self._rust else 0.0
        outside = 1.0 - (rust - self._rust_start) / self._wall if self._rust else float("nan")
        out = (self._steps * self.num_envs / self._wall, outside, self._wall / self._steps)
        self._steps, self._wall, self._rust_start = 0, 0.0, rust
        return out

    def close(self) -> None:
        self._close()


def leader_arm(num_envs: int, repeat: int, worlds: str = "shared") -> Arm:
    """The single-agent vector env (``TandemLift/Leader-v0``, ``scenario="random"``), its Rust
    batch call timed."""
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
    original = core.step
    rust = [0.0]

    def timed(*args):
        t = time.perf_counter()
        out = original(*args)
        rust[0] += time.perf_counter() - t
        return out

    vec.unwrapped._batch.core = _Timed(core, timed)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (64, num_envs, 2)).astype(np.float32)
    return Arm(num_envs, lambda k: vec.step(acts[k]), vec.close, lambda: rust[0])


def interleaved(arms: list[Arm], seconds: float, slice_s: float) -> list[tuple]:
    """Each arm stepped for `seconds` in turns of `slice_s`, the order reversed every round;
    every arm's :meth:`Arm.take` afterwards."""
    rounds = max(1, round(seconds / slice_s))
    for r in range(rounds):
        for arm in arms if r % 2 == 0 else arms[::-1]:
            arm.run(seconds / rounds)
    return [arm.take() for arm in arms]


def measure(
    num_envs: int, repeat: int, seconds: float, worlds: str = "shared"
) -> tuple[float, float, float]:
    """One measurement of the single-agent vector env on its own: (env-steps/s, share outside
    Rust, seconds per batch step)."""
    arm = leader_arm(num_envs, repeat, worlds)
    arm.run(seconds)
    out = arm.take()
    arm.close()
    return out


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
        help="plant layouts to measure, in turns (the first is the rows' own)",
    )
    ap.add_argument("--slice", type=float, default=0.25, help="seconds per turn of a layout")
    args = ap.parse_args()
    threads = os.environ.get("RAYON_NUM_THREADS", f"default ({os.cpu_count()} cores)")
    print(f"TandemLift/Leader-v0, scenario=random, rayon threads: {threads}")
    print(f"load average before: {os.getloadavg()[0]:.1f}")
    compare = len(args.worlds) > 1
    print(
        f"{'worlds':>8} {'envs':>6} {'periods/step':>12} {'env-steps/s':>12} {'sim-s/s':>9} "
        f"{'ms/batch':>9} {'outside Rust':>13} {'x 1-env':>8}"
        + (f" {args.worlds[0] + '/' + args.worlds[1] + ' (range)':>27}" if compare else "")
    )
    for repeat in args.repeats:
        single: dict[str, float] = {}
        for n in sorted(set(args.envs) | {1}):
            arms = [leader_arm(n, repeat, w) for w in args.worlds]
            # Warm-up: first steps after a reset allocate.
            interleaved(arms, 0.2 * len(arms), 0.2)
            trials = [interleaved(arms, args.seconds, args.slice) for _ in range(args.trials)]
            for arm in arms:
                arm.close()
            ratios = [t[0][0] / t[-1][0] for t in trials]
            for j, w in enumerate(args.worlds):
                rate, outside, per_batch = (
                    statistics.median(t[j][i] for t in trials) for i in range(3)
                )
                if n == 1:
                    single[w] = rate
                if n not in args.envs:
                    continue
                ratio = (
                    f" {statistics.median(ratios):>12.2f} ({min(ratios):.2f}-{max(ratios):.2f})"
                    if compare and j == len(args.worlds) - 1
                    else ""
                )
                print(
                    f"{w:>8} {n:>6} {repeat:>12} {rate:>12.0f} {rate * 0.01 * repeat:>9.1f} "
                    f"{per_batch * 1e3:>9.3f} {outside * 100:>12.1f}% {rate / single[w]:>8.2f}"
                    + ratio
                )
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
