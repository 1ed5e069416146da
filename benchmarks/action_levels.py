"""Env-steps per second and simulated seconds per second at each action level, 64 sub-envs.

For each ``action_level`` (``payload_force``, ``acceleration``, ``ctbr``, ``rotor_thrusts``) a
native vector env of the follower (``residual`` mode, random actions in [-1, 1], the default
``action_repeat``: 5 periods of the level, so 50 ms per step at the outer levels and 10 ms at the
inner ones) is stepped for ``--seconds``; each figure is the median of ``--trials``. Random
residuals end some episodes early (and their resets cost time); ``--zeros`` flies the baseline.
The machines are shared, so each row also gives its simulated seconds per second as a ratio to
``payload_force``'s measured in the same run: the levels below it add the flight controller's
override and, at the inner levels, five times as many batch calls per simulated second.
Run: ``python benchmarks/action_levels.py [--envs 64] [--seconds 3] [--trials 3] [--zeros]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import gymnasium as gym
import numpy as np

import tandemlift  # noqa: F401  (registers the ids)

LEVELS = ("payload_force", "acceleration", "ctbr", "rotor_thrusts")


def measure(level: str, num_envs: int, seconds: float, zeros: bool) -> tuple[float, float]:
    """(env-steps/s, simulated s/s) of one run; ``zeros``: zero residuals (the baseline)."""
    vec = gym.make_vec(
        "TandemLift/Follower-v0",
        num_envs=num_envs,
        vectorization_mode="vector_entry_point",
        scenario="random",
        action_mode="residual",
        action_level=level,
    )
    vec.reset(seed=0)
    step_seconds = vec.unwrapped.core.step_seconds
    rng = np.random.default_rng(0)
    dim = vec.single_action_space.shape[0]
    acts = rng.uniform(-1, 1, (64, num_envs, dim)).astype(np.float32)
    if zeros:
        acts[:] = 0.0
    steps = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        vec.step(acts[steps % 64])
        steps += 1
    wall = time.perf_counter() - start
    vec.close()
    rate = steps * num_envs / wall
    return rate, rate * step_seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--seconds", type=float, default=3.0, help="wall time per measurement")
    ap.add_argument("--trials", type=int, default=3, help="measurements per row (median)")
    ap.add_argument(
        "--zeros", action="store_true", help="zero residuals (no episode ends early, no resets)"
    )
    args = ap.parse_args()
    threads = os.environ.get("RAYON_NUM_THREADS", f"default ({os.cpu_count()} cores)")
    print(f"TandemLift/Follower-v0, residual, random, {args.envs} envs, threads: {threads}")
    print(f"{'level':>14} {'step [ms]':>9} {'env-steps/s':>12} {'sim-s/s':>9} {'x force':>8}")
    base = None
    for level in LEVELS:
        runs = [measure(level, args.envs, args.seconds, args.zeros) for _ in range(args.trials)]
        rate = statistics.median(r[0] for r in runs)
        sim = statistics.median(r[1] for r in runs)
        base = sim if base is None else base
        step_ms = 1e3 * sim / rate
        print(f"{level:>14} {step_ms:>9.0f} {rate:>12.0f} {sim:>9.1f} {sim / base:>8.3f}")


if __name__ == "__main__":
    main()
