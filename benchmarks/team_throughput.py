"""Env-steps per second of the team vector env against the single-agent vector env, same run.

Both fly ``scenario="random"`` with random actions from Python at ``--envs`` sub-envs: the
single-agent ``TandemLift/Leader-v0`` vector env (one learned UAV, measured as
``env_throughput.py`` measures it) and
:class:`tandemlift.envs.TeamVectorEnv` (both learned; one env-step moves both agents, so it is
two agent-steps). The two are measured alternately, ``--trials`` times each, and the ratio of
their medians is reported: on a shared machine the ratio is steadier than either rate. With
``--worlds shared per_env`` the team env is also measured with one Rapier world per sub-env
(alternately with the others) and the ratio shared / per-env is reported.
Run: ``python benchmarks/team_throughput.py [--envs 64] [--seconds 3] [--trials 3]
[--worlds shared per_env]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import env_throughput  # benchmarks/ is the script's folder, first on sys.path
import numpy as np

from tandemlift.envs import TeamVectorEnv


def _rate(step, num_envs: int, seconds: float) -> float:
    steps = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        step(steps % 64)
        steps += 1
    return steps * num_envs / (time.perf_counter() - start)


def single_rate(num_envs: int, repeat: int, seconds: float) -> float:
    return env_throughput.measure(num_envs, repeat, seconds)[0]


def team_rate(num_envs: int, repeat: int, seconds: float, worlds: str = "shared") -> float:
    # `replace` for both, as the single-agent vector env's default: the same task per agent.
    vec = TeamVectorEnv(
        num_envs,
        worlds=worlds,
        scenario="random",
        action_repeat=repeat,
        leader_action_mode="replace",
        follower_action_mode="replace",
    )
    vec.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = [
        {a: rng.uniform(-1, 1, (num_envs, 2)).astype(np.float32) for a in vec.agents}
        for _ in range(64)
    ]
    rate = _rate(lambda k: vec.step(acts[k]), num_envs, seconds)
    vec.close()
    return rate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--envs", type=int, default=64)
    ap.add_argument("--repeat", type=int, default=5, help="action_repeat (outer periods/step)")
    ap.add_argument("--seconds", type=float, default=3.0, help="wall time per measurement")
    ap.add_argument("--trials", type=int, default=3, help="measurements of each (median)")
    ap.add_argument(
        "--worlds",
        nargs="+",
        default=["shared"],
        choices=["shared", "per_env"],
        help="team plant layouts to measure (the first is compared with the single-agent env)",
    )
    args = ap.parse_args()
    threads = os.environ.get("RAYON_NUM_THREADS", f"default ({os.cpu_count()} cores)")
    print(
        f"scenario=random, {args.envs} envs, action_repeat {args.repeat}, rayon threads: {threads}"
    )
    single: list[float] = []
    team: dict[str, list[float]] = {w: [] for w in args.worlds}
    for _ in range(args.trials):
        single.append(single_rate(args.envs, args.repeat, args.seconds))
        for w in args.worlds:
            team[w].append(team_rate(args.envs, args.repeat, args.seconds, w))
    s = statistics.median(single)
    rates = {w: statistics.median(v) for w, v in team.items()}
    t = rates[args.worlds[0]]
    print(f"{'env':>30} {'env-steps/s':>12} {'agent-steps/s':>14}")
    print(f"{'single-agent (Leader)':>30} {s:>12.0f} {s:>14.0f}")
    for w, r in rates.items():
        print(f"{'team (both learned), ' + w:>30} {r:>12.0f} {2 * r:>14.0f}")
    print(f"team ({args.worlds[0]}) / single-agent env-steps: {t / s:.3f}")
    if len(args.worlds) > 1:
        a, b = args.worlds[0], args.worlds[1]
        print(f"team {a} / {b} env-steps: {rates[a] / rates[b]:.3f}")


if __name__ == "__main__":
    main()
