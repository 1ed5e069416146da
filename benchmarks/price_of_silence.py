"""The price of silence: the paper's silent pair against the communicating pair, and what of the
link's worth survives latency and loss.

Flies the baseline (``tandemlift._core.BaselineRun``) on task files that extend each scenario
with a ``[link]`` and the communicating follower (``[task.follower] law = "formation"``,
``baselines/src/formation_control.rs``):

- the main table: the silent pair (the named scenario as it is) and the communicating pair with a
  perfect link, on noise1-3 and the held-out set, ``--seeds`` seeds each;
- the sweep: the communicating pair at latencies of 0, 50 and 200 ms and losses of 0, 10 and
  50 %, on noise3 (the paper's hardest row), the same seeds;
- the learned teams (``--rows teams`` or ``all``): the co-trained pair without a channel
  (``--silent-team``, default ``train/policies/team_silent_link``) and with one
  (``--channel-team``, default ``train/policies/team_channel``), both over a perfect link on the
  main table's scenarios, the channel team again with every message lost (``drop_probability``
  1: what it flies on without what it hears) and over every link of the sweep. Each team
  flies the scenario extended by the ``[link]`` alone (the paper's stacks under it, which act on
  nothing that arrives: what travels between the learned agents is their own messages), all
  seeds of a row in one native team batch (``tandemlift.episodes.run_episodes``, as
  ``tandemlift evaluate --team`` flies them), with the environments' default gain set.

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
from tandemlift.episodes import DEFAULT_GAINS, run_episodes
from tandemlift.intervals import mean_ci95
from tandemlift.seats import load_pair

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


ROWS = ("all", "analytic", "teams")
SILENT_TEAM = "team, no channel"
CHANNEL_TEAM = "team, learned channel"
CUT = f"{CHANNEL_TEAM}, every message lost"


def task_text(scenario: str, latency_ms: int, drop: float, formation: bool = True) -> str:
    """``scenario`` over a link of this latency and loss, flown by the communicating pair (or,
    without ``formation``, by the paper's stacks: what a learned team flies on)."""
    source = str(Path(scenario).resolve()) if scenario.endswith(".toml") else scenario
    text = (
        f'extends = "{source}"\n\n[link]\nenabled = true\nlatency = {latency_ms / 1000.0!r}\n'
        f"drop_probability = {drop!r}\n"
    )
    return text + ('\n[task.follower]\nlaw = "formation"\n' if formation else "")


def link_name(latency_ms: int, drop: float) -> str:
    return f"link {latency_ms} ms, {drop:.0%} lost"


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
            pair = link_name(latency, drop)
            scenarios = table if (latency, drop) == (0, 0.0) else (sweep,)
            for scenario in scenarios:
                path = folder / f"{Path(scenario).stem}_{latency}ms_{int(drop * 100)}pc.toml"
                path.write_text(task_text(scenario, latency, drop))
                for seed in seeds:
                    out.append((pair, scenario, seed, path))
    return out


def team_jobs(
    folder: Path, table: tuple[str, ...], sweep: str, silent: Path, channel: Path
) -> list[tuple[str, Path, str, Path]]:
    """Every (row name, team folder, scenario, task file) of the learned teams: both over a
    perfect link on ``table``, the channel team over every other link on ``sweep``."""
    out = []
    for latency in LATENCIES_MS:
        for drop in DROPS:
            perfect = (latency, drop) == (0, 0.0)
            for scenario in table if perfect else (sweep,):
                path = folder / f"team_{Path(scenario).stem}_{latency}ms_{int(drop * 100)}pc.toml"
                path.write_text(task_text(scenario, latency, drop, formation=False))
                if perfect:
                    out.append((SILENT_TEAM, silent, scenario, path))
                    out.append((CHANNEL_TEAM, channel, scenario, path))
                    cut = folder / f"team_{Path(scenario).stem}_cut.toml"
                    cut.write_text(task_text(scenario, 0, 1.0, formation=False))
                    out.append((CUT, channel, scenario, cut))
                else:
                    out.append(
                        (f"{CHANNEL_TEAM}, {link_name(latency, drop)}", channel, scenario, path)
                    )
    return out


def fly_team(job: tuple[str, Path, str, Path], seeds: list[int]) -> list[dict]:
    """One row of a learned team: every seed in one native team batch."""
    pair, team, scenario, path = job
    lineup = load_pair(team, name=pair)
    rows = []
    for e in run_episodes(
        lineup, Path(scenario).stem, seeds, DEFAULT_GAINS, env_scenario=str(path)
    ):
        row = {"pair": pair, "scenario": e.scenario, "seed": e.seed}
        row.update({k: e.rmse[k] for k in METRICS})
        row["failure"] = e.failure or ""
        rows.append(row)
    return rows


def read_rows(path: Path) -> list[dict]:
    """The episodes of an earlier run's ``episodes.csv`` (``--merge``)."""
    with path.open(newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r["seed"] = int(r["seed"])
        r.update({k: float(r[k]) for k in METRICS})
    return rows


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

    on = {(s["pair"], s["scenario"]): s for s in lines if s["scenario"] == Path(sweep).stem}
    fig, axes = plt.subplots(1, len(METRICS), figsize=(4 * len(METRICS), 3.4))
    for ax, k in zip(axes, METRICS, strict=True):
        for kind, prefix, style in (
            ("communicating", "", "-"),
            ("team + channel", f"{CHANNEL_TEAM}, ", ":"),
        ):
            for drop in DROPS:
                names = [
                    CHANNEL_TEAM
                    if prefix and (lat, drop) == (0, 0.0)
                    else prefix + link_name(lat, drop)
                    for lat in LATENCIES_MS
                ]
                pts = [on.get((n, Path(sweep).stem)) for n in names]
                if any(p is None for p in pts):
                    continue
                ax.errorbar(
                    LATENCIES_MS,
                    [p[k][0] for p in pts],
                    yerr=[p[k][1] for p in pts],
                    marker="o",
                    linestyle=style,
                    capsize=3,
                    label=f"{kind}, {drop:.0%} lost",
                )
        for name, color in (("silent", "k"), (SILENT_TEAM, "tab:gray")):
            if (name, Path(sweep).stem) in on:
                label = "silent (the paper's)" if name == "silent" else name
                ax.axhline(
                    on[(name, Path(sweep).stem)][k][0], color=color, linestyle="--", label=label
                )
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
    ap.add_argument(
        "--rows",
        choices=ROWS,
        default="all",
        help="the analytic pairs, the learned teams or both (default all)",
    )
    ap.add_argument("--silent-team", type=Path, default=Path("train/policies/team_silent_link"))
    ap.add_argument("--channel-team", type=Path, default=Path("train/policies/team_channel"))
    ap.add_argument(
        "--team-seeds",
        type=int,
        default=None,
        help="seeds 0..N-1 of the learned teams' rows (default: --seeds)",
    )
    ap.add_argument(
        "--merge",
        type=Path,
        action="append",
        default=[],
        help="an earlier run's episodes.csv whose rows join this one's (repeatable)",
    )
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    seeds = list(range(args.seeds))
    team_seeds = list(range(args.seeds if args.team_seeds is None else args.team_seeds))
    rows: list[dict] = [r for path in args.merge for r in read_rows(path)]
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.workers) as pool:
        table = tuple(args.scenarios.split(",")) if args.scenarios else MAIN_SCENARIOS
        if args.rows in ("all", "analytic"):
            rows += list(pool.map(fly, jobs(Path(tmp), seeds, table, args.sweep)))
        if args.rows in ("all", "teams"):
            todo = team_jobs(Path(tmp), table, args.sweep, args.silent_team, args.channel_team)
            for batch in pool.map(lambda job: fly_team(job, team_seeds), todo):
                rows += batch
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
