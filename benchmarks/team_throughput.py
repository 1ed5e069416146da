"""Env-steps per second of the team vector env against the single-agent vector env, same run.

Both fly ``scenario="random"`` with random actions from Python at ``--envs`` sub-envs: the
single-agent ``TandemLift/Leader-v0`` vector env (one learned UAV, measured as
``env_throughput.py`` measures it) and
:class:`tandemlift.envs.TeamVectorEnv` (both learned; one env-step moves both agents, so it is
two agent-steps). All are built once and stepped in turns of ``--slice`` seconds (the order
reversed every round), ``--seconds`` each per trial, and the ratio of their medians is reported:
on a shared machine the ratio is steadier than either rate. With ``--worlds shared per_env`` the
team env is also measured with one Rapier world per sub-env, in the same turns, and the median
of the trials' ratios shared / per-env is reported with their range.
Run: ``python benchmarks/team_throughput.py [--envs 64] [--seconds 3] [--trials 3]
[--worlds shared per_env] [--slice 0.25]``.
"""

from __future__ import annotations

import argparse
import os
import statistics

import env_throughput  # benchmarks/ is the script's folder, first on sys.path
import numpy as np

from tandemlift.envs import TeamVectorEnv


def team_arm(num_envs: int, repeat: int, worlds: str = "shared") -> env_throughput.Arm:
    """The team vector env (both agents learned), ``scenario="random"``, random actions."""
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
    return env_throughput.Arm(num_envs, lambda k: vec.step(acts[k]), vec.close)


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
    ap.add_argument("--slice", type=float, default=0.25, help="seconds per turn of an env")
    args = ap.parse_args()
    threads = os.environ.get("RAYON_NUM_THREADS", f"default ({os.cpu_count()} cores)")
    print(
        f"scenario=random, {args.envs} envs, action_repeat {args.repeat}, rayon threads: {threads}"
        f", load average before: {os.getloadavg()[0]:.1f}"
    )
    arms = [env_throughput.leader_arm(args.envs, args.repeat)] + [
        team_arm(args.envs, args.repeat, w) for w in args.worlds
    ]
    env_throughput.interleaved(arms, 0.2 * len(arms), 0.2)
    trials = [
        [t[0] for t in env_throughput.interleaved(arms, args.seconds, args.slice)]
        for _ in range(args.trials)
    ]
    for arm in arms:
        arm.close()
    s = statistics.median(t[0] for t in trials)
    rates = {w: statistics.median(t[1 + j] for t in trials) for j, w in enumerate(args.worlds)}
    t = rates[args.worlds[0]]
    print(f"{'env':>30} {'env-steps/s':>12} {'agent-steps/s':>14}")
    print(f"{'single-agent (Leader)':>30} {s:>12.0f} {s:>14.0f}")
    for w, r in rates.items():
        print(f"{'team (both learned), ' + w:>30} {r:>12.0f} {2 * r:>14.0f}")
    print(f"team ({args.worlds[0]}) / single-agent env-steps: {t / s:.3f}")
    if len(args.worlds) > 1:
        a, b = args.worlds[0], args.worlds[1]
        ratios = [x[1] / x[2] for x in trials]
        print(
            f"team {a} / {b} env-steps: {statistics.median(ratios):.3f} (median of the trials' "
            f"ratios; range {min(ratios):.3f}-{max(ratios):.3f})"
        )
    print(f"load average after: {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
