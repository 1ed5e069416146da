"""How training scales through Ray Tune trials: the same trials run one at a time on every core
(``--cpus-per-trial`` = all, ``--max-concurrent 1``) and side by side on one core each, through
``tandemlift.train.sweep``. It reports each mode's sweep wall time, the sweep's steps per wall
second and the trainers' own steps per second (``training.json``), so the gain of spreading trials
(over cores here, over machines on a cluster) is measured against a trainer that already uses
every core.

    .venv/bin/python benchmarks/ray_sweep.py                     # PPO, 2 seeds x 40k steps
    .venv/bin/python benchmarks/ray_sweep.py --trainer team --config train/configs/team/team.toml
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_sweep(args: argparse.Namespace, out: Path, cpus: int, concurrent: int) -> dict:
    cmd = [sys.executable, "-m", "tandemlift.train.sweep", args.config, "--seeds", args.seeds]
    cmd += ["--trainer", args.trainer, "--set", f"{args.budget_key}={args.steps}"]
    cmd += ["--cpus-per-trial", str(cpus), "--max-concurrent", str(concurrent)]
    cmd += ["--eval-scenarios", "S", "--eval-seeds", "1", "--out", str(out)]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.DEVNULL, timeout=3600)
    wall = time.perf_counter() - t0
    # one record per trial (a team trial's leader/ and follower/ share theirs)
    records = []
    for trial in sorted(out.glob("trial_*/checkpoint_*")):
        first = sorted(trial.glob("**/training.json"))[0]
        records.append(json.loads(first.read_text()))
    rates = [r["steps_per_second"] for r in records]
    steps = sum(r["total_timesteps"] for r in records)
    return {"wall": wall, "rates": rates, "steps": steps}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--config", default=str(ROOT / "train/configs/follower.toml"))
    p.add_argument("--trainer", default="ppo")
    p.add_argument("--seeds", default="2", help="trials (seeds), as sweep.py --seeds")
    p.add_argument("--steps", type=int, default=40_000, help="budget per trial")
    p.add_argument("--budget-key", default="ppo.total_timesteps")
    args = p.parse_args(argv)
    cores = os.cpu_count() or 1
    print(f"{cores} cores; load average before: {os.getloadavg()[0]:.2f}")
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, cpus, concurrent in [("one at a time", cores, 1), ("side by side", 1, cores)]:
            r = run_sweep(args, Path(tmp) / name.replace(" ", "_"), cpus, concurrent)
            results[name] = r
            rates = ", ".join(f"{x:.0f}" for x in r["rates"])
            print(
                f"{name}: {cpus} CPU(s) per trial, {concurrent} at once: sweep {r['wall']:.0f} s, "
                f"{r['steps'] / r['wall']:.0f} steps/s over the sweep; the trainers' own steps/s "
                f"{rates}",
                flush=True,
            )
    a, b = results["one at a time"], results["side by side"]
    print(f"load average after: {os.getloadavg()[0]:.2f}")
    print(f"side by side / one at a time: sweep wall {a['wall'] / b['wall']:.2f}x faster")
    return 0


if __name__ == "__main__":
    sys.exit(main())
