"""The ``tandemlift`` command line.

``tandemlift run SCENARIO --out DIR [--seed N] [--scenario-file F]`` runs the paper's baseline on a
named scenario, writes ``DIR/trace.csv``, ``DIR/metrics.json`` and PNG plots (for the planning
scenarios ``obstacles`` and ``popup`` also ``DIR/map.png``), and prints our RMSEs beside the
paper's. ``tandemlift evaluate --role R --policy P [--policy P2 ...] --out DIR`` compares policies
with the baseline under identical disturbances (:mod:`tandemlift.evaluate`). Both take ``--gains
tuned|paper``, the baseline's gain set. ``tandemlift list`` lists the named scenarios.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from tandemlift import _core
from tandemlift.envs import ROLES
from tandemlift.paper import PAPER_RMSE, UNITS


class _Progress:
    """A one-line progress bar on stderr (no extra dependency)."""

    def __init__(self, label: str, stream=sys.stderr):
        self.label = label
        self.stream = stream
        self.start = time.perf_counter()
        self.interactive = stream.isatty()
        self.last_pct = -10

    def __call__(self, t: float, duration: float) -> None:
        pct = int(100 * min(t / duration, 1.0)) if duration > 0 else 100
        wall = time.perf_counter() - self.start
        rtf = t / wall if wall > 0 else float("inf")
        bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
        msg = f"{self.label} [{bar}] {pct:3d}%  t={t:6.1f}/{duration:.1f} s  {rtf:5.0f}x real time"
        if self.interactive:
            self.stream.write("\r" + msg)
            if pct >= 100:
                self.stream.write("\n")
        elif pct >= self.last_pct + 10 or pct >= 100 and self.last_pct < 100:
            self.stream.write(msg + "\n")
            self.last_pct = pct
        self.stream.flush()


def write_trace_csv(trace: dict[str, np.ndarray], path: Path) -> None:
    names = list(trace.keys())
    data = np.column_stack([np.asarray(trace[n], dtype=float) for n in names])
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.9g")


def format_table(scenario: str, metrics: dict) -> str:
    """Markdown table of our RMSEs beside the paper's for this scenario."""
    ours = metrics["rmse"]
    paper = PAPER_RMSE.get(scenario, {})
    rows = ["| metric | ours | paper | unit |", "|---|---|---|---|"]
    for key, value in ours.items():
        ref = paper.get(key)
        ref_s = f"{ref:.3f}" if ref is not None else "-"
        rows.append(f"| {key} | {value:.3f} | {ref_s} | {UNITS.get(key, '')} |")
    return "\n".join(rows)


def cmd_run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    run = _core.BaselineRun(
        args.scenario, seed=args.seed, scenario_file=args.scenario_file, gains=args.gains
    )
    progress = _Progress(f"{args.scenario} seed {args.seed}")
    while not run.done:
        run.advance(1.0)
        progress(run.time, run.duration)
    trace = run.trace()
    metrics = run.metrics()
    metrics["gains"] = args.gains
    write_trace_csv(trace, out / "trace.csv")
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, sort_keys=True) + "\n")
    if not args.no_plots:
        from tandemlift.plots import plot_run, plot_world

        title = f"{args.scenario} (seed {args.seed}, {args.gains} gains)"
        for p in plot_run(trace, out, title=title):
            print(f"wrote {p}")
        world = run.world()
        if world is not None:
            print(f"wrote {plot_world(world, trace, out, title=title)}")
    print(f"wrote {out / 'trace.csv'} and {out / 'metrics.json'}")
    print()
    print(format_table(args.scenario, metrics))
    if "goal_reached" in metrics:
        clearance = metrics.get("min_clearance")
        clearance_s = "-" if clearance is None else f"{clearance:.2f} m"
        print(
            f"\ngoal reached: {'yes' if metrics['goal_reached'] else 'no'} "
            f"(final distance {metrics['goal_distance']:.2f} m, {metrics['replans']} replan(s), "
            f"min clearance {clearance_s})"
        )
    if metrics.get("failure"):
        print(f"\nrun ended early: {metrics['failure']}")
    return 0


def parse_seeds(text: str) -> list[int]:
    """``20`` (seeds 0..19), ``5-9`` or ``1,4,7``."""
    text = text.strip()
    try:
        if "," in text:
            seeds = [int(x) for x in text.split(",")]
        elif "-" in text:
            lo, hi = (int(x) for x in text.split("-", 1))
            seeds = list(range(lo, hi + 1))
        else:
            seeds = list(range(int(text)))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"bad seed list {text!r}: {exc}") from exc
    if not seeds or min(seeds) < 0:
        raise argparse.ArgumentTypeError(f"bad seed list {text!r}: need non-negative seeds")
    return seeds


def cmd_evaluate(args: argparse.Namespace) -> int:
    from tandemlift import evaluate as ev

    policies = []
    for spec in args.policy:
        if spec == "baseline":
            policies.append(ev.baseline(args.role))
        else:
            try:
                policies.append(ev.load_trained(Path(spec), args.role))
            except (FileNotFoundError, ValueError, KeyError) as exc:
                print(f"tandemlift: error: policy {spec}: {exc}", file=sys.stderr)
                return 2
    names = [p.name for p in policies]
    if len(set(names)) != len(names):
        print(f"tandemlift: error: policy names repeat: {names}", file=sys.stderr)
        return 2
    # Scenario names (and every other setting) are checked by the Rust core when evaluate()
    # builds the environments, before the first episode; main() reports its error.
    scenarios = [s for s in args.scenarios.split(",") if s]
    out = Path(args.out)
    _, rows = ev.evaluate(
        args.role,
        policies,
        scenarios,
        args.seeds,
        out,
        progress=None if args.quiet else (lambda msg: print(msg, file=sys.stderr)),
        gains=args.gains,
    )
    print((out / "summary.md").read_text())
    print(f"wrote {out}/episodes.csv, summary.csv, summary.md and plots ({args.gains} gains)")
    return 0


def cmd_list(_args: argparse.Namespace) -> int:
    for name in _core.scenario_names():
        print(name)
    return 0


def _env_default(name: str):
    """The environments' default of keyword ``name`` (``_core.env_keywords``)."""
    return next(k["default"] for k in _core.env_keywords() if k["name"] == name)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tandemlift", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run the paper's baseline on a scenario")
    run.add_argument("scenario", help="scenario name (see `tandemlift list`)")
    run.add_argument("--out", required=True, help="output folder")
    run.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    run.add_argument(
        "--scenario-file",
        default=None,
        help="TOML file overriding the scenario's plant, sensors and disturbances",
    )
    run.add_argument(
        "--gains",
        choices=_core.gain_set_names(),
        default=_env_default("gains"),
        help="the baseline's gains: tuned for this plant (default) or the paper's published ones",
    )
    run.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    run.set_defaults(func=cmd_run)
    ev = sub.add_parser(
        "evaluate", help="compare policies with the baseline under identical disturbances"
    )
    ev.add_argument(
        "--role",
        choices=list(dict.fromkeys(ROLES.values())),
        required=True,
        help="which UAV the policies fly (the other keeps the baseline)",
    )
    ev.add_argument(
        "--policy",
        action="append",
        required=True,
        help="`baseline` or a folder written by train/train_ppo.py; repeatable",
    )
    ev.add_argument(
        "--scenarios",
        default="noise1,noise2,noise3",
        help="comma-separated scenario names (default: the paper's noise rows)",
    )
    ev.add_argument(
        "--seeds",
        type=parse_seeds,
        default=parse_seeds("20"),
        help="`20` (seeds 0-19, default), `5-9` or `1,4,7`",
    )
    ev.add_argument(
        "--gains",
        choices=_core.gain_set_names(),
        default=_env_default("gains"),
        help="the baseline's gains in every environment (the baseline's UAVs and a learned "
        "policy's partner): tuned for this plant (default) or the paper's published ones",
    )
    ev.add_argument("--out", required=True, help="output folder")
    ev.add_argument("--quiet", action="store_true", help="no per-episode lines")
    ev.set_defaults(func=cmd_evaluate)
    lst = sub.add_parser("list", help="list the named scenarios")
    lst.set_defaults(func=cmd_list)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except _core.TandemLiftError as exc:
        print(f"tandemlift: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
