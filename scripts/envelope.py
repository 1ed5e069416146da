"""Where the baseline meets the paper's figures and where not, and why: the tables of
``docs/ENVELOPE.md``.

Every cell is a task file that extends a named scenario or a held-out task and overrides its
payload, cables or disturbance row; the script writes them into a temporary folder (``--keep
DIR`` keeps them there) and flies each with the baseline, once per gain set of ``--gains``.
A cell meets the paper when each of x_e, y_e, eta1 and eta2, rounded to the printed three
decimals, is at most the paper's figure for its disturbance row (Simulation 1 for row 0, the
noise table for rows 1-3). A cell that misses is flown again on noiseless sensors
(``[sensors] preset = "none"``), and its reason says whether the miss is the sensors' noise
(met without it), the cables going slack, a failure, or the closed loop itself::

    .venv/bin/python scripts/envelope.py masses            # figure8, 0.3-0.8 kg, `tandemlift run`
    .venv/bin/python scripts/envelope.py grid              # the random scenario's ranges x rows
    .venv/bin/python scripts/envelope.py grid --only "figure8 m" --seeds 5
    .venv/bin/python scripts/envelope.py heldout --seeds 20
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import tandemlift
from tandemlift.run_files import read_metrics_json

ROOT = Path(__file__).resolve().parent.parent
HELDOUT = ROOT / "tasks" / "scenarios" / "heldout"
METRICS = ("x_e", "y_e", "eta1", "eta2")

#: The paper's figures per disturbance row: Simulation 1 (row 0) and the noise table (rows 1-3).
PAPER = {
    0: {"x_e": 0.36, "y_e": 0.42, "eta1": 0.13, "eta2": 0.13},
    1: {"x_e": 0.75, "y_e": 0.69, "eta1": 0.33, "eta2": 0.29},
    2: {"x_e": 0.77, "y_e": 0.82, "eta1": 0.52, "eta2": 0.6},
    3: {"x_e": 0.9, "y_e": 0.82, "eta1": 0.55, "eta2": 0.56},
}
#: The disturbance rows as force variances on (leader, follower) [N^2]; row 0 has none.
ROWS = {0: (0.0, 0.0), 1: (0.5, 0.5), 2: (1.5, 0.5), 3: (1.5, 1.5)}
#: The named scenario of each row on the figure-8.
FIGURE8_ROWS = {0: "figure8", 1: "noise1", 2: "noise2", 3: "noise3"}
#: A cable is slack below this tension [N] (the plant's nominal tension is m_p g / 2, ~2.5 N).
SLACK_TENSION = 0.05


def slack_seconds(trace: dict) -> float:
    """How long either cable was slack in flight (the first row, before the cables are loaded,
    left out) [s]."""
    t = trace["t"]
    flying = t > t[0]
    period = float(t[1] - t[0]) if len(t) > 1 else 0.0
    return max(
        period * int(((trace[k] < SLACK_TENSION) & flying).sum())
        for k in ("tension_L", "tension_F")
    )


@dataclass
class Cell:
    """One task of the grid: a base scenario with overrides (TOML tables) and its row."""

    label: str
    base: str
    row: int
    payload: dict[str, float] = field(default_factory=dict)
    disturbance: bool = False
    noiseless: bool = False

    def text(self) -> str:
        lines = [f"extends = {json.dumps(self.base)}"]
        if self.payload:
            lines.append("[plant.payload]")
            lines += [f"{k} = {v}" for k, v in self.payload.items()]
        if self.disturbance:
            leader, follower = ROWS[self.row]
            lines += ["[disturbance.leader_force]", f"variance = {leader}"]
            lines += ["[disturbance.follower_force]", f"variance = {follower}"]
        if self.noiseless:
            lines += ["[sensors]", 'preset = "none"']
        return "\n".join(lines) + "\n"

    def write(self, folder: Path) -> Path:
        name = self.label.replace(" ", "_").replace("/", "-").replace(",", "")
        path = folder / f"{name}{'_noiseless' if self.noiseless else ''}.toml"
        path.write_text(self.text())
        return path


def meets(rmse: dict[str, float], row: int) -> list[str]:
    """The metrics over the paper's figure of ``row`` (rounded to the printed precision)."""
    return [m for m in METRICS if round(rmse[m], 3) > PAPER[row][m]]


def fly(task: Path, seed: int, gains: str) -> tuple[dict, float]:
    """The run's metrics and how long a cable was slack [s]."""
    trace, metrics = tandemlift.run_baseline(str(task), seed=seed, gains=gains)
    return metrics, slack_seconds(trace)


def fly_seeds(task: Path, seeds: list[int], gains: str) -> tuple[dict, float]:
    """The mean RMSE over ``seeds`` (a failed run counts with what it flew) and the failed
    seeds with their failures, and the longest a cable was slack in one run [s]."""
    runs = [fly(task, s, gains) for s in seeds]
    rmse = {m: sum(r["rmse"][m] for r, _ in runs) / len(runs) for m in METRICS}
    failed = [
        (s, r["failure"]) for s, (r, _) in zip(seeds, runs, strict=True) if r["failure"] is not None
    ]
    return {"rmse": rmse, "failed": failed}, max(slack for _, slack in runs)


def met(summary: dict, row: int) -> bool:
    return not summary["failed"] and not meets(summary["rmse"], row)


def reason(
    cell: Cell, folder: Path, seeds: list[int], gains: str, summary: dict, slack: float
) -> str:
    """Why a cell misses the paper's figures, from what it flew and a noiseless rerun."""
    why = [f"seed {s} failed: {f}" for s, f in summary["failed"]]
    if slack > 0.0:
        why.append(f"a cable went slack ({slack:.2f} s in all)")
    quiet = Cell(cell.label, cell.base, cell.row, cell.payload, cell.disturbance, noiseless=True)
    q, _ = fly_seeds(quiet.write(folder), seeds, gains)
    if met(q, cell.row):
        why.append("sensor noise: met on noiseless sensors")
    elif q["failed"]:
        why.append(f"fails on noiseless sensors too (seeds {[s for s, _ in q['failed']]})")
    else:
        over = ", ".join(f"{m} {q['rmse'][m]:.3f}" for m in meets(q["rmse"], cell.row))
        why.append(f"the closed loop: misses on noiseless sensors too ({over})")
    return "; ".join(why)


def cells_line(metrics: dict, row: int) -> str:
    over = set(meets(metrics["rmse"], row))
    return " | ".join(
        f"**{metrics['rmse'][m]:.3f}**" if m in over else f"{metrics['rmse'][m]:.3f}"
        for m in METRICS
    )


def masses(args: argparse.Namespace, folder: Path) -> None:
    """figure8 at 0.3-0.8 kg on the simulation cables, seed 0, through `tandemlift run`."""
    exe = Path(sys.executable).parent / "tandemlift"
    print("| m_p [kg] | gains | x_e | y_e | eta1 | eta2 | meets | why not |")
    print("|---|---|---|---|---|---|---|---|")
    for m in (0.3, 0.4, 0.5, 0.6, 0.7, 0.8):
        cell = Cell(f"figure8 m_p {m}", "figure8", 0, {"mass": m})
        task = cell.write(folder)
        for gains in args.gains:
            out = folder / f"run_{m}_{gains}"
            cmd = [str(exe), "run", str(task), "--seed", "0", "--out", str(out), "--no-plots"]
            subprocess.run([*cmd, "--gains", gains], check=True, capture_output=True)
            metrics = read_metrics_json(out / "metrics.json")
            summary = {"rmse": metrics["rmse"], "failed": []}
            if metrics["failure"] is not None:
                summary["failed"] = [(0, metrics["failure"])]
            ok = met(summary, 0)
            why = ""
            if not ok:
                _, slack = fly(task, 0, gains)
                why = reason(cell, folder, [0], gains, summary, slack)
            print(
                f"| {m} | {gains} | {cells_line(summary, 0)} | {'yes' if ok else 'no'} | {why} |",
                flush=True,
            )


def grid_cells() -> list[Cell]:
    """The coarse grid: the random scenario's payload and cable ranges (their corners), its
    optional inertia range and two bar lengths about the simulation payload, on the figure-8
    under every row; the switch at the corners; the held-out tasks under every row."""
    payloads: list[tuple[str, dict[str, float]]] = []
    for m in (0.4, 0.6):
        for cable in (0.15, 0.22):
            payloads.append(
                (f"m {m}, l {cable}", {"mass": m, "cable_leader": cable, "cable_follower": cable})
            )
    for l1, l2 in ((0.15, 0.22), (0.22, 0.15)):
        payloads.append((f"l1 {l1}, l2 {l2}", {"cable_leader": l1, "cable_follower": l2}))
    for izz in (0.06, 0.11):
        payloads.append((f"I_zz {izz}", {"izz": izz}))
    for length in (0.8, 1.2):
        payloads.append((f"L {length}", {"length": length}))
    cells = [
        Cell(f"figure8 {label}", FIGURE8_ROWS[row], row, payload)
        for label, payload in payloads
        for row in ROWS
    ]
    cells += [Cell(f"switch {label}", "switch", 0, payload) for label, payload in payloads[:4]]
    for task in ("circle", "lane_change", "rounded_rectangle"):
        path = str(HELDOUT / f"{task}.toml")
        cells += [Cell(f"{task} row {row}", path, row, disturbance=True) for row in ROWS]
    return cells


def grid(args: argparse.Namespace, folder: Path) -> None:
    seeds = list(range(args.seeds))
    print(f"Mean RMSE over seeds {seeds[0]}-{seeds[-1]}." if len(seeds) > 1 else "Seed 0.")
    print()
    print("| task | row | gains | x_e | y_e | eta1 | eta2 | meets | why not |")
    print("|---|---|---|---|---|---|---|---|---|")
    # The switch has no figure in the paper (Simulation 2 reports that tracking recovers), and
    # the held-out tasks fly other references: all are held to the figures of their row.
    for cell in grid_cells():
        if args.only and not cell.label.startswith(args.only):
            continue
        task = cell.write(folder)
        for gains in args.gains:
            summary, slack = fly_seeds(task, seeds, gains)
            ok = met(summary, cell.row)
            why = "" if ok else reason(cell, folder, seeds, gains, summary, slack)
            print(
                f"| {cell.label} | {cell.row} | {gains} | {cells_line(summary, cell.row)} | "
                f"{'yes' if ok else 'no'} | {why} |",
                flush=True,
            )


def heldout(args: argparse.Namespace, folder: Path) -> None:
    """Every held-out task over seeds 0..N-1: the failed seeds of each gain set, diagnosed."""
    rows = {"circle": 2, "lane_change": 1, "rounded_rectangle": 3}
    print("| task | gains | failed seeds | mean x_e | mean y_e | mean eta1 | mean eta2 |")
    print("|---|---|---|---|---|---|---|")
    failures = []
    for task, row in rows.items():
        cell = Cell(task, str(HELDOUT / f"{task}.toml"), row)
        path = cell.write(folder)
        for gains in args.gains:
            runs = [fly(path, seed, gains) for seed in range(args.seeds)]
            failed = [s for s, (m, _) in enumerate(runs) if m["failure"] is not None]
            means = [sum(m["rmse"][k] for m, _ in runs) / len(runs) for k in METRICS]
            print(
                f"| {task} | {gains} | {failed or '-'} | "
                + " | ".join(f"{v:.3f}" for v in means)
                + " |",
                flush=True,
            )
            for s in failed:
                m, slack = runs[s]
                summary = {"rmse": m["rmse"], "failed": [(s, m["failure"])]}
                failures.append((task, gains, s, reason(cell, folder, [s], gains, summary, slack)))
    for task, gains, s, why in failures:
        print(f"- {task}, {gains}, seed {s}: {why}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("what", choices=["masses", "grid", "heldout"])
    p.add_argument(
        "--gains",
        type=lambda s: s.split(","),
        default=["tuned", "tuned_fixed"],
        help="comma-separated gain sets to fly (default: tuned,tuned_fixed)",
    )
    p.add_argument(
        "--seeds",
        type=int,
        help="seeds 0..N-1 (default: 20 for heldout, 1 for grid; masses flies seed 0)",
    )
    p.add_argument("--only", help="grid: only the cells whose label starts with this")
    p.add_argument("--keep", type=Path, help="write the task files into this folder and keep them")
    args = p.parse_args(argv)
    if args.seeds is None:
        args.seeds = 20 if args.what == "heldout" else 1
    for g in args.gains:
        if g not in tandemlift._core.gain_set_names():
            p.error(f"unknown gain set {g!r}")
    run = {"masses": masses, "grid": grid, "heldout": heldout}[args.what]
    if args.keep:
        args.keep.mkdir(parents=True, exist_ok=True)
        run(args, args.keep)
    else:
        with tempfile.TemporaryDirectory() as d:
            run(args, Path(d))
    return 0


if __name__ == "__main__":
    sys.exit(main())
