"""Evaluate policy pairs in the two-agent env and check the co-training targets.

    python -m tandemlift.train.evaluate_team --out DIR [--seeds 20]
        [--scenarios noise1,noise2,noise3] [--heldout] [--pair NAME=LEADER,FOLLOWER ...]
        [--team train/policies/team] [--ray ADDR]

A pair names who flies each UAV: ``baseline`` or a policy folder (a single-agent one such as
``train/policies/leader``, or a co-trained actor ``train/policies/team/leader``; loaded without
unpickling, :func:`tandemlift.seats.load_pair`). The default pairs are ``baseline`` (both baseline),
``team`` (both co-trained actors of ``--team``) and ``mixed`` (the separately trained shipped
leader and follower). Every pair flies the same (scenario, seed) list: sub-env ``i`` of a
``TeamVectorEnv`` batch is seeded with seed ``i`` of the list, which fixes the sensor noise and
the disturbance streams, so every pair meets the same disturbances. The episodes are the jobs
``tandemlift evaluate --team`` flies (:func:`tandemlift.episodes.grid_jobs`, each pair's seeds
of a scenario in one native batch) on its grid (:mod:`tandemlift.grid`; ``--ray``: as Ray tasks,
the same bits); the pairs here are named, where ``--team`` crosses every leader with every
follower, and the co-training targets below are this script's own.
``--heldout`` adds the held-out scenarios (``tasks/scenarios/heldout/*.toml``).

Outputs in ``--out``: ``episodes.csv``, ``summary.csv``, ``summary.md`` and plots, as
``tandemlift evaluate`` writes them (:func:`tandemlift.evaluate.write_outputs`), and
``targets.md`` / ``targets.json``: the targets of the co-training with their numbers:
on each noise row, ``team`` against ``baseline``: eta2 at most 0.7x, x_e and y_e no worse (the
team's mean at most the baseline's plus the 95 % half-width of the paired per-seed difference),
no more failures; on the held-out scenarios no more failures than the baseline; and eta2 below
``mixed``'s on every scenario.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from tandemlift import evaluate as ev
from tandemlift import grid
from tandemlift.episodes import Episode, batch_jobs, episodes_of_result, grid_jobs, read_episodes
from tandemlift.intervals import paired_ci95
from tandemlift.seats import Lineup, load_pair

# The source tree this module sits in (python/tandemlift/train/): the shipped policies and the
# held-out scenarios are its data.
ROOT = Path(__file__).resolve().parents[3]
HELDOUT = sorted(
    str(p.relative_to(ROOT)) for p in (ROOT / "tasks/scenarios/heldout").glob("*.toml")
)
NOISE = ["noise1", "noise2", "noise3"]
ETA2_RATIO = 0.7


def evaluate_pairs(
    pairs: list[Lineup],
    scenarios: list[str],
    seeds: list[int],
    progress=None,
    reuse: list[Episode] = (),
    ray: str | None = None,
) -> list[Episode]:
    """Every pair on every scenario and seed, flown as ``tandemlift evaluate --team`` flies them
    (:func:`tandemlift.episodes.grid_jobs`, a pair's seeds of a scenario in one native batch, on
    the grid of :mod:`tandemlift.grid`, through Ray with ``ray``); in the order (scenario, pair,
    seed). A (pair, scenario) whose every seed is in ``reuse`` (same pair name) is taken from
    there instead of flown again; a scenario file is named relative to the repository."""
    old = {(e.policy, e.scenario, e.seed): e for e in reuse}
    fresh = {
        sc: [p for p in pairs if not all((p.name, sc, s) in old for s in seeds)] for sc in scenarios
    }
    where = {sc: str(ROOT / sc) for sc in scenarios if sc.endswith(".toml")}
    jobs = [
        job
        for sc in scenarios
        for job in grid_jobs(fresh[sc], [sc], seeds, keep_traces=True, env_scenarios=where)
    ]
    t0 = time.perf_counter()

    def report(result: grid.JobResult, _done: int) -> None:
        eps = [e for _, e in episodes_of_result(result.job, result.value, result.error)]
        eta2 = np.mean([e.rmse["eta2"] for e in eps])
        fails = sum(e.failure is not None for e in eps)
        progress(
            f"{ev.scenario_label(result.job.scenario)} {result.job.lineup.name}: eta2 "
            f"{eta2:.3f}, {fails} failures ({time.perf_counter() - t0:.0f} s)"
        )

    outcome = grid.run(batch_jobs(jobs), ray=ray, on_result=report if progress else None)
    if outcome.interrupted:
        raise KeyboardInterrupt
    flown = {(e.policy, e.scenario, e.seed): e for e in ev.episodes_of(outcome)}
    keys = [(p.name, sc, s) for sc in scenarios for p in pairs for s in seeds]
    return [flown[k] if k in flown else old[k] for k in keys]


def _paired(episodes, a: str, b: str, sc: str, metric: str) -> tuple[float, float, float, float]:
    """Means of ``a`` and ``b`` and the mean and 95 % half-width of the per-seed difference."""
    ea = {e.seed: e.rmse[metric] for e in episodes if e.policy == a and e.scenario == sc}
    eb = {e.seed: e.rmse[metric] for e in episodes if e.policy == b and e.scenario == sc}
    seeds = sorted(set(ea) & set(eb))
    diff, half = paired_ci95([ea[s] for s in seeds], [eb[s] for s in seeds])
    return (
        float(np.mean([ea[s] for s in seeds])),
        float(np.mean([eb[s] for s in seeds])),
        diff,
        half,
    )


def _failures(episodes, policy: str, sc: str) -> int:
    return sum(e.failure is not None for e in episodes if e.policy == policy and e.scenario == sc)


def targets(
    episodes: list[Episode], team: str, baseline: str, mixed: str | None
) -> list[dict[str, Any]]:
    """One row per (scenario, target): the numbers and whether the target is met."""
    rows = []
    scenarios = list(dict.fromkeys(e.scenario for e in episodes))
    for sc in scenarios:
        label = ev.scenario_label(sc)
        held_out = sc not in NOISE
        if not held_out:
            t, b, _, _ = _paired(episodes, team, baseline, sc, "eta2")
            rows.append(
                {
                    "scenario": label,
                    "target": f"eta2 <= {ETA2_RATIO} x baseline",
                    "value": f"{t:.3f} vs {b:.3f} (x{t / b:.2f})",
                    "met": bool(t <= ETA2_RATIO * b),
                }
            )
            for m in ("x_e", "y_e"):
                t, b, d, half = _paired(episodes, team, baseline, sc, m)
                rows.append(
                    {
                        "scenario": label,
                        "target": f"{m} no worse than baseline (95 % CI of the paired difference)",
                        "value": f"{t:.3f} vs {b:.3f} (diff {d:+.3f} ± {half:.3f})",
                        "met": bool(d - half <= 0.0),
                    }
                )
        ft, fb = _failures(episodes, team, sc), _failures(episodes, baseline, sc)
        rows.append(
            {
                "scenario": label,
                "target": "no more failures than baseline",
                "value": f"{ft} vs {fb}",
                "met": bool(ft <= fb),
            }
        )
        if mixed is not None:
            t, x, d, half = _paired(episodes, team, mixed, sc, "eta2")
            rows.append(
                {
                    "scenario": label,
                    "target": "eta2 below the mixed pair's",
                    "value": f"{t:.3f} vs {x:.3f} (diff {d:+.3f} ± {half:.3f})",
                    "met": bool(t < x),
                }
            )
    return rows


def targets_markdown(rows: list[dict[str, Any]], n: int) -> str:
    lines = ["| scenario | target | value | met |", "|---|---|---|---|"]
    for r in rows:
        met = "yes" if r["met"] else "**no**"
        lines.append(f"| {r['scenario']} | {r['target']} | {r['value']} | {met} |")
    met = sum(r["met"] for r in rows)
    lines.append("")
    lines.append(f"{met} of {len(rows)} targets met, {n} seeds per scenario.")
    lines.append(
        "x_e, y_e: no worse means the paired per-seed difference (team minus baseline) has a "
        "95 % interval reaching 0 or below (its lower end <= 0)."
    )
    return "\n".join(lines) + "\n"


def parse_pair(text: str) -> tuple[str, str, str]:
    name, sep, rest = text.partition("=")
    leader, comma, follower = rest.partition(",")
    if not sep or not comma or not name:
        raise argparse.ArgumentTypeError(f"--pair {text!r}: expected NAME=LEADER,FOLLOWER")
    return name, leader, follower


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1 (default 20)")
    parser.add_argument("--scenarios", default=",".join(NOISE))
    parser.add_argument("--heldout", action="store_true", help="add tasks/scenarios/heldout/")
    parser.add_argument("--team", default=str(ROOT / "train/policies/team"))
    parser.add_argument(
        "--reuse",
        type=Path,
        default=None,
        help="an earlier episodes.csv: its (pair, scenario) batches are not flown again",
    )
    parser.add_argument(
        "--pair", action="append", type=parse_pair, default=None, metavar="NAME=LEADER,FOLLOWER"
    )
    parser.add_argument(
        "--ray",
        default=None,
        metavar="ADDRESS",
        help="run the episodes as Ray tasks: local, auto or a cluster address (the same bits)",
    )
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)  # tiny networks: threads only add overhead (the env uses rayon)
    if args.pair is None:
        args.pair = [
            ("baseline", "baseline", "baseline"),
            ("team", f"{args.team}/leader", f"{args.team}/follower"),
            ("mixed", str(ROOT / "train/policies/leader"), str(ROOT / "train/policies/follower")),
        ]
    try:
        pairs = [load_pair(leader=lead, follower=fol, name=name) for name, lead, fol in args.pair]
    except ValueError as exc:  # a folder that does not load, or seats that cannot fly together
        print(f"evaluate_team: error: {exc}", file=sys.stderr)
        return 2
    scenarios = [s for s in args.scenarios.split(",") if s] + (HELDOUT if args.heldout else [])
    seeds = list(range(args.seeds))
    t0 = time.perf_counter()
    reuse = read_episodes(args.reuse) if args.reuse else []
    episodes = evaluate_pairs(
        pairs, scenarios, seeds, lambda s: print(s, flush=True), reuse, ray=args.ray
    )
    ev.write_outputs(episodes, args.out)
    names = [p.name for p in pairs]
    if {"team", "baseline"} <= set(names):
        rows = targets(episodes, "team", "baseline", "mixed" if "mixed" in names else None)
        (args.out / "targets.md").write_text(targets_markdown(rows, len(seeds)))
        (args.out / "targets.json").write_text(json.dumps(rows, indent=2) + "\n")
        print(targets_markdown(rows, len(seeds)))
    print(f"{len(episodes)} episodes in {time.perf_counter() - t0:.0f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
