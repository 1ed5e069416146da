"""An evaluation grid one episode at a time, in batches, and through Ray, in one run: wall times,
their ratios, and whether all wrote the same files byte for byte.

    .venv/bin/python benchmarks/ray_grid.py                       # 3 scenarios x 20 seeds x 2
    .venv/bin/python benchmarks/ray_grid.py --seeds 2 --scenarios S   # a quick look

The grid is ``tandemlift evaluate``'s (``evaluate.evaluate``, outputs and plots written): the
baseline and a trained policy (default the shipped follower) on noise1-3. Serial runs first, in
this process: one episode per env (``one_at_a_time``), then each policy's seeds of a scenario in
one native batch (the default; its plants share Rapier worlds, its rayon threads use every core),
and "serial" below is the one-at-a-time run; then a private local Ray starts on all cores
(timed on its own: ``ray.init``, which ``tandemlift evaluate --ray`` pays once per command and a
running cluster not at all) and the same grid runs through it, in batches. Ratios: serial /
batches, serial / Ray grid (a Ray that is up), and serial / (start + grid + shutdown) (the whole
``--ray`` command). The machine's load average is printed
before and after, since other work on a shared machine moves both times. ``--torch-threads 1``
gives the serial run the Ray workers' single PyTorch thread (the CLI's serial run has PyTorch's
default, one per core), so that only the parallelism differs.

The machine's own ceiling is measured in the same run too (``--no-pool`` skips it): the same
jobs in a plain ``ProcessPoolExecutor`` of one single-threaded process per core, outputs
written the same way. Two processes on two cores do not run at twice the speed of one on a
shared or virtual machine (memory bandwidth, turbo, the host's other guests); serial / pool is
what any scheduler could get here, and Ray / pool is how much of it Ray keeps.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import cloudpickle
import torch

from tandemlift import evaluate as ev
from tandemlift import policy_files as pf
from tandemlift.cli import parse_seeds

ROOT = Path(__file__).resolve().parents[1]


def same_files(a: Path, b: Path) -> tuple[bool, list[str]]:
    names = sorted(p.name for p in a.iterdir())
    differ = [
        n for n in names if not (b / n).is_file() or (a / n).read_bytes() != (b / n).read_bytes()
    ]
    differ += sorted(set(p.name for p in b.iterdir()) - set(names))
    return not differ, names


def _single_threaded() -> None:
    torch.set_num_threads(1)  # as a Ray worker (OMP_NUM_THREADS=1)


def _run_job(blob: bytes) -> ev.Episode:
    return cloudpickle.loads(blob).run()


def run_pool(role: str, policies, scenarios, seeds, out: Path) -> None:
    """The grid's jobs on one plain process per core (no Ray), outputs written as evaluate()
    writes them."""
    jobs = ev.episode_jobs(role, policies, scenarios, seeds, keep_traces=True)
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(os.cpu_count(), mp_context=ctx, initializer=_single_threaded) as pool:
        episodes = list(pool.map(_run_job, [cloudpickle.dumps(j) for j in jobs]))
    ev.write_outputs(episodes, out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--role", default="follower")
    p.add_argument("--policy", default=str(ROOT / "train/policies/follower"))
    p.add_argument("--scenarios", default="noise1,noise2,noise3")
    p.add_argument("--seeds", type=parse_seeds, default=parse_seeds("20"))
    p.add_argument(
        "--torch-threads",
        type=int,
        default=None,
        help="PyTorch threads of the serial run (default: PyTorch's own, as the CLI has; a Ray "
        "worker has one, OMP_NUM_THREADS=1)",
    )
    p.add_argument("--no-pool", action="store_true", help="skip the plain-process ceiling")
    args = p.parse_args(argv)
    if args.torch_threads:
        torch.set_num_threads(args.torch_threads)
    import ray

    policies = [ev.baseline(args.role), pf.load_trained(Path(args.policy), args.role)]
    scenarios = args.scenarios.split(",")
    n = len(scenarios) * len(args.seeds) * len(policies)
    print(
        f"grid: {len(scenarios)} scenarios x {len(args.seeds)} seeds x {len(policies)} policies "
        f"= {n} episodes; {os.cpu_count()} cores; torch threads here {torch.get_num_threads()}; "
        f"ray {ray.__version__}"
    )
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        t0 = time.perf_counter()
        ev.evaluate(
            args.role, policies, scenarios, args.seeds, out=out / "serial", one_at_a_time=True
        )
        serial = time.perf_counter() - t0
        print(f"serial, one episode at a time: {serial:.1f} s", flush=True)
        t0 = time.perf_counter()
        ev.evaluate(args.role, policies, scenarios, args.seeds, out=out / "batched")
        batched = time.perf_counter() - t0
        print(f"serial, in batches: {batched:.1f} s", flush=True)
        pool = None
        if not args.no_pool:
            t0 = time.perf_counter()
            run_pool(args.role, policies, scenarios, args.seeds, out / "pool")
            pool = time.perf_counter() - t0
            print(f"plain processes, one per core: {pool:.1f} s", flush=True)
        t0 = time.perf_counter()
        ray.init(address="local", include_dashboard=False, logging_level="warning")
        start = time.perf_counter() - t0
        try:
            t0 = time.perf_counter()
            ev.evaluate(args.role, policies, scenarios, args.seeds, out=out / "ray", ray="auto")
            through_ray = time.perf_counter() - t0
        finally:
            t0 = time.perf_counter()
            ray.shutdown()
            stop = time.perf_counter() - t0
        identical, names = same_files(out / "serial", out / "ray")
        identical = identical and same_files(out / "serial", out / "batched")[0]
        if pool is not None:
            identical = identical and same_files(out / "serial", out / "pool")[0]
    print(f"ray: start {start:.1f} s, grid {through_ray:.1f} s, shutdown {stop:.1f} s")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"speed-up, batches: {serial / batched:.2f}x ({serial:.1f} s / {batched:.1f} s)")
    print(
        f"speed-up, Ray (in batches) up: {serial / through_ray:.2f}x "
        f"({serial:.1f} s / {through_ray:.1f} s)"
    )
    whole = start + through_ray + stop
    print(f"speed-up, whole --ray command: {serial / whole:.2f}x ({serial:.1f} s / {whole:.1f} s)")
    if pool is not None:
        print(
            f"machine ceiling (serial / plain processes): {serial / pool:.2f}x; "
            f"Ray keeps {pool / through_ray:.0%} of it"
        )
    print(f"identical files ({', '.join(names)}): {'yes' if identical else 'NO'}")
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
