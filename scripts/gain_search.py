"""Random search over the baseline's gains on this plant, scored against the paper's figures.

Each candidate multiplies the paper's simulation gains (leader k1 k2 k3 k_v k_w, follower k_F1
k_F2 k_d b_d M_d) and the cable-loop gains (align_kp, align_kd, attitude_wn) by log-uniform
factors, then flies ``figure8`` and ``noise3`` on a few seeds through the ``run_scenario``
example, all seeds of a scenario in one call (the binary flies them together, their plants in
one shared Rapier world: each run the bits of its run alone). The score is the mean over the
paper's six figure-8 metrics of RMSE / paper value, plus the noise3 x_e and y_e over the paper's
row (``--noise1``: and noise1's eta2 and F_Fy_hat), plus 10 per failed run; ``--estimators``
adds the UKFs' process noise to the search. With ``--experiment`` it starts from the
experiments' gains and scores x_e and y_e of ``S`` and ``U`` against the flights.
Prints the best candidates as JSON lines. Run from the repository root after
``cargo build --release -p tandemlift-tasks --examples``:
``python3 scripts/gain_search.py --candidates 200 --seeds 0 1``.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
from concurrent.futures import ThreadPoolExecutor

BIN = "./target/release/examples/run_scenario"
LEADER = {"k1": 3.0, "k2": 1.0, "k3": 5.0, "k_v": 5.0, "k_w": 11.0}
FOLLOWER = {"k_F1": 1.0, "k_F2": 3.0, "k_d": 13.6, "b_d": 2.0, "M_d": 1.5}
CABLE = {"align_kp": 6.0, "align_kd": 14.0, "attitude_wn": 20.0}
PAPER = {"x_e": 0.36, "y_e": 0.42, "eta1": 0.13, "eta2": 0.13, "F_Fx_hat": 0.75, "F_Fy_hat": 0.25}
NOISE3 = {"x_e": 0.9, "y_e": 0.82}
NOISE1 = {"eta2": 0.29, "F_Fy_hat": 0.4}
# UKF tuning the paper leaves open (CableLoopGains fields), searched with --estimators.
ESTIMATORS = {
    "force_process": 0.3,
    "uav_velocity_process": 0.1,
    "p1_position_process": 0.01,
    "p1_velocity_process": 0.05,
    "p1_accel_process": 0.3,
    "p1_rate_tau": 0.03,
    "ff_follower_tau": 3.0,
}

EXPERIMENT_LEADER = {"k1": 3.0, "k2": 0.1, "k3": 1.0, "k_v": 3.0, "k_w": 30.0}
EXPERIMENT_FOLLOWER = {"k_F1": 0.04, "k_F2": 4.0, "k_d": 12.26, "b_d": 2.0, "M_d": 2.0}
EXPERIMENT = {"S": {"x_e": 0.3176, "y_e": 0.1366}, "U": {"x_e": 0.2835, "y_e": 0.1376}}


def fly(scenario: str, seeds: list[int], cand: dict[str, float] | None) -> list[dict]:
    """The metrics of one run per seed, in seed order, flown together by one call of the
    binary; ``cand`` None flies the binary's default (``tuned``) gains."""
    env = dict(os.environ)
    # One seed prints one object, several an array (tasks/examples/run_scenario.rs).
    argv = [BIN, scenario, ",".join(str(s) for s in seeds)]

    def runs(stdout: str) -> list[dict]:
        got = json.loads(stdout)
        return got if len(seeds) > 1 else [got]

    if cand is None:
        out = subprocess.run(argv, env=env, capture_output=True, text=True, check=True)
        return runs(out.stdout)
    env["TL_LEADER"] = ",".join(str(cand[k]) for k in LEADER)
    env["TL_FOLLOWER"] = ",".join(str(cand[k]) for k in FOLLOWER)
    # The UKF tuning is always pinned (to the paper-set defaults unless searched), so a pass is
    # reproducible whatever the binary's default gain set.
    loop = {
        **ESTIMATORS,
        **{k: v for k, v in cand.items() if k not in LEADER and k not in FOLLOWER},
    }
    env["TL_GAINS"] = ",".join(f"{k}={v}" for k, v in loop.items())
    out = subprocess.run(argv, env=env, capture_output=True, text=True, check=True)
    return runs(out.stdout)


def score(
    cand: dict[str, float],
    seeds: list[int],
    weights: dict[str, float],
    with_noise1: bool,
) -> tuple[float, dict]:
    total, fails, summary = 0.0, 0, {}
    figure8, noise3 = fly("figure8", seeds, cand), fly("noise3", seeds, cand)
    noise1 = fly("noise1", seeds, cand) if with_noise1 else []
    for i in range(len(seeds)):
        m = figure8[i]
        fails += m["failure"] is not None
        for k in PAPER:
            summary[k] = summary.get(k, 0.0) + m["rmse"][k] / len(seeds)
        n = noise3[i]
        fails += n["failure"] is not None
        for k in NOISE3:
            summary["n3_" + k] = summary.get("n3_" + k, 0.0) + n["rmse"][k] / len(seeds)
        if with_noise1:
            o = noise1[i]
            fails += o["failure"] is not None
            for k in NOISE1:
                summary["n1_" + k] = summary.get("n1_" + k, 0.0) + o["rmse"][k] / len(seeds)
    total = sum(weights.get(k, 1.0) * summary[k] / p for k, p in PAPER.items()) / len(PAPER)
    total += sum(summary["n3_" + k] / p for k, p in NOISE3.items()) / len(NOISE3)
    if with_noise1:
        total += sum(summary["n1_" + k] / p for k, p in NOISE1.items()) / len(NOISE1)
    summary["failures"] = fails
    return total + 10.0 * fails, summary


def score_experiment(cand: dict[str, float], seeds: list[int]) -> tuple[float, dict]:
    """The experiments' S and U: mean of x_e and y_e over the paper's flight RMSE."""
    total, fails, summary = 0.0, 0, {}
    for sc, target in EXPERIMENT.items():
        for m in fly(sc, seeds, cand):
            fails += m["failure"] is not None
            for k, p in target.items():
                key = f"{sc}_{k}"
                summary[key] = summary.get(key, 0.0) + m["rmse"][k] / len(seeds)
                total += m["rmse"][k] / p / len(seeds) / 4
    summary["failures"] = fails
    return total + 10.0 * fails, summary


def validate(
    cand: dict[str, float] | None, seeds: list[int], scenarios: list[str], workers: int
) -> None:
    """Mean RMSE and failed seeds of one gain set on each scenario (held-out check)."""
    with ThreadPoolExecutor(workers) as pool:
        runs = list(pool.map(lambda sc: fly(sc, seeds, cand), scenarios))
    for sc, flown in zip(scenarios, runs, strict=True):
        ms = list(zip(seeds, flown, strict=True))
        mean = {k: sum(m["rmse"][k] for _, m in ms) / len(ms) for k in PAPER}
        failed = [sd for sd, m in ms if m["failure"] is not None]
        print(sc, " ".join(f"{k}={v:.2f}" for k, v in mean.items()), "failed:", failed)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--candidates", type=int, default=200)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--spread", type=float, default=4.0, help="max factor from the paper's gain")
    ap.add_argument("--rng", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--estimators", action="store_true", help="also search the UKFs' process noise")
    ap.add_argument("--noise1", action="store_true", help="also score noise1's eta2 and F_Fy_hat")
    ap.add_argument(
        "--defaults",
        action="store_true",
        help="with --validate: fly the default (tuned) gains of gains.rs, no overrides",
    )
    ap.add_argument(
        "--experiment", action="store_true", help="the experiments' gains, scored on S and U"
    )
    ap.add_argument(
        "--validate",
        nargs="+",
        metavar="SCENARIO",
        help="only fly the --around gains on these scenarios and --seeds",
    )
    ap.add_argument("--around", help="JSON object of gains to search around (default: paper's)")
    ap.add_argument(
        "--weight",
        nargs="+",
        default=[],
        metavar="METRIC=W",
        help="weight of a figure-8 metric in the score (default 1 each)",
    )
    args = ap.parse_args()
    weights = {k: float(w) for k, w in (kv.split("=") for kv in args.weight)}
    loop = {**CABLE, **(ESTIMATORS if args.estimators else {})}
    rng = random.Random(args.rng)
    if args.experiment:
        base = {**EXPERIMENT_LEADER, **EXPERIMENT_FOLLOWER, **loop}

        def scorer(c: dict[str, float]) -> tuple[float, dict]:
            return score_experiment(c, args.seeds)
    else:
        base = {**LEADER, **FOLLOWER, **loop}

        def scorer(c: dict[str, float]) -> tuple[float, dict]:
            return score(c, args.seeds, weights, args.noise1)

    if args.around:
        base.update(json.loads(args.around))
    if args.validate:
        validate(None if args.defaults else base, args.seeds, args.validate, args.workers)
        return
    cands = [dict(base)]
    for _ in range(args.candidates - 1):
        cands.append({k: v * args.spread ** rng.uniform(-1, 1) for k, v in base.items()})
    with ThreadPoolExecutor(args.workers) as pool:
        results = list(pool.map(lambda c: (*scorer(c), c), cands))
    results.sort(key=lambda r: r[0])
    for s, summary, cand in results[:10]:
        print(json.dumps({"score": round(s, 3), "metrics": summary, "gains": cand}))
    print(json.dumps({"start": results[[r[2] for r in results].index(base)][:2]}))


if __name__ == "__main__":
    main()
