"""The price of silence: the paper's silent pair against the communicating pair, and what of the
link's worth survives latency and loss.

Flies the baseline (``tandemlift._core.BaselineRun``) on task files that extend each scenario
with a ``[link]`` and the communicating follower (``[task.follower] law = "formation"``,
``baselines/src/formation_control.rs``):

- the main table: the silent pair (the named scenario as it is) and the communicating pair with a
  perfect link, on noise1-3 and the held-out set, ``--seeds`` seeds each;
- the sweep: the communicating pair at latencies of 0, 50 and 200 ms and losses of 0, 10 and
  50 %, on noise3 (the paper's hardest row), the same seeds.

The paper's pair with a perfect link is the silent pair: its stacks read nothing from the link
(``tasks/src/closed_loop/link.rs``; a unit test there shows the flight is bit-identical), so it
is not flown twice. Writes ``episodes.csv`` (every episode), ``summary.md`` (means with 95 %
intervals of the mean, failures) and ``latency.png`` (RMSE against latency, a line per loss)
into ``--out``.

``python benchmarks/price_of_silence.py --seeds 20 --out runs/price_of_silence``
"""

from __future__ import annotations

import argparse
import csv
import math
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from tandemlift import _core
from tandemlift.evaluate import mean_ci95

METRICS = ("x_e", "y_e", "eta1", "eta2")
MAIN_SCENARIOS = (
    "noise1",
    "noise2",
    "noise3",
    "tasks/scenarios/heldout/circle.toml",
    "tasks/scenarios/heldout/lane_change.toml",
    "tasks/scenarios/heldout/rounded_rectangle.toml",
)
SWEEP_SCENARIO = "noise3"
LATENCIES_MS = (0, 50, 200)
DROPS = (0.0, 0.1, 0.5)


def task_text(scenario: str, latency_ms: int, drop: float) -> str:
    """``scenario`` flown by the communicating pair over a link of this latency and loss."""
    source = str(Path(scenario).resolve()) if scenario.endswith(".toml") else scenario
    return (
        f'extends = "{source}"\n\n[link]\nenabled = true\nlatency = {latency_ms / 1000.0!r}\n'
        f'drop_probability = {drop!r}\n\n[task.follower]\nlaw = "formation"\n'
    )


def fly(job: tuple[str, str, int, Path | str]) -> dict:
    pair, scenario, seed, path = job
    run = _core.BaselineRun(str(path), seed)
    run.advance(1e9)
    m = run.metrics()
    row = {"pair": pair, "scenario": Path(scenario).stem, "seed": seed}
    row.update({k: m["rmse"][k] for k in METRICS})
    row["failure"] = m["failure"] or ""
    return row


def jobs(
    folder: Path, seeds: list[int], table: tuple[str, ...], sweep: str
) -> list[tuple[str, str, int, Path | str]]:
    """Every episode to fly: the silent and the perfectly linked pair on the ``table``
    scenarios, the communicating pair over every other link on ``sweep``."""
    out = []
    for scenario in table:
        for seed in seeds:
            out.append(("silent", scenario, seed, scenario))
    for latency in LATENCIES_MS:
        for drop in DROPS:
            pair = f"link {latency} ms, {drop:.0%} lost"
            scenarios = table if (latency, drop) == (0, 0.0) else (sweep,)
            for scenario in scenarios:
                path = folder / f"{Path(scenario).stem}_{latency}ms_{int(drop * 100)}pc.toml"
                path.write_text(task_text(scenario, latency, drop))
                for seed in seeds:
                    out.append((pair, scenario, seed, path))
    return out


def summary(rows: list[dict]) -> list[dict]:
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in rows:
        groups.setdefault((r["pair"], r["scenario"]), []).append(r)
    out = []
    for (pair, scenario), rs in groups.items():
        flown = [r for r in rs if not r["failure"]]
        line = {"pair": pair, "scenario": scenario, "episodes": len(rs)}
        line["failures"] = len(rs) - len(flown)
        for k in METRICS:
            line[k] = mean_ci95([r[k] for r in flown])[::2] if flown else (math.nan, math.nan)
        out.append(line)
    return out


def markdown(lines: list[dict]) -> str:
    head = "| pair | scenario | " + " | ".join(METRICS) + " | failures |"
    rule = "|" + " --- |" * (len(METRICS) + 3)
    body = [
        f"| {s['pair']} | {s['scenario']} | "
        + " | ".join(f"{s[k][0]:.3f} ± {s[k][1]:.3f}" for k in METRICS)
        + f" | {s['failures']}/{s['episodes']} |"
        for s in lines
    ]
    return "\n".join([head, rule, *body]) + "\n"


def plot(lines: list[dict], path: Path, sweep: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    silent = next(s for s in lines if s["pair"] == "silent" and s["scenario"] == Path(sweep).stem)
    fig, axes = plt.subplots(1, len(METRICS), figsize=(4 * len(METRICS), 3.4))
    for ax, k in zip(axes, METRICS, strict=True):
        for drop in DROPS:
            pts = [
                next(
                    s
                    for s in lines
                    if s["pair"] == f"link {lat} ms, {drop:.0%} lost"
                    and s["scenario"] == Path(sweep).stem
                )[k]
                for lat in LATENCIES_MS
            ]
            ax.errorbar(
                LATENCIES_MS,
                [p[0] for p in pts],
                yerr=[p[1] for p in pts],
                marker="o",
                capsize=3,
                label=f"communicating, {drop:.0%} lost",
            )
        ax.axhline(silent[k][0], color="k", linestyle="--", label="silent (the paper's)")
        ax.set_xlabel("latency [ms]")
        ax.set_title(f"{k} RMSE, {Path(sweep).stem}")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20, help="seeds 0..N-1 of every scenario")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("runs/price_of_silence"))
    ap.add_argument(
        "--sweep",
        default=SWEEP_SCENARIO,
        help="the scenario of the latency and loss sweep (default noise3)",
    )
    ap.add_argument(
        "--scenarios",
        help="comma-separated scenarios of the main table (default noise1-3 and the held-out set)",
    )
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.workers) as pool:
        table = tuple(args.scenarios.split(",")) if args.scenarios else MAIN_SCENARIOS
        todo = jobs(Path(tmp), list(range(args.seeds)), table, args.sweep)
        rows = list(pool.map(fly, todo))
    with (args.out / "episodes.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    lines = summary(rows)
    (args.out / "summary.md").write_text(markdown(lines))
    plot(lines, args.out / "latency.png", args.sweep)
    print(markdown(lines))
    print(f"wrote {args.out}/episodes.csv, summary.md and latency.png")


if __name__ == "__main__":
    main()
