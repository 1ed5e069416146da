"""Pairings of a leader and a follower policy on the two-agent env, ``tandemlift evaluate --team``.

Every (leader, follower) pair given flies every (scenario, seed) of the list in the team env; a
seat (:mod:`tandemlift.seats`) is the paper's baseline or a policy folder (single-agent or
co-trained: a team actor has exactly its role's spaces, so either kind takes either seat of its
role). A pair is a two-seat :class:`~tandemlift.seats.Lineup` named ``"<leader> + <follower>"``;
its episodes are :mod:`tandemlift.episodes`' records flown by the same runner as the
single-agent evaluation's, so the tables, plots and the Ray grid (:mod:`tandemlift.grid`) are
:mod:`tandemlift.evaluate`'s; :func:`write_pairing` adds the pairing matrix (mean eta2, mean y_e
and failure rate per pair).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from tandemlift.episodes import DEFAULT_GAINS, METRICS, Episode, EpisodeJob, grid_jobs
from tandemlift.intervals import mean_ci95
from tandemlift.seats import Lineup, Seat, load_seats

#: The pairing matrix's quantities: (column, title).
MATRIX = (("eta2_mean", "mean eta2 RMSE [rad/s]"), ("y_e_mean", "mean y_e RMSE [m]"))


def load_players(specs: list[str], role: str, trust_pickle: bool = False) -> list[Seat]:
    """The seats of one role: :func:`tandemlift.seats.load_seats` under the name the command line
    (``tandemlift evaluate --team``) calls."""
    return load_seats(specs, role, trust_pickle)


def pairs(leaders: list[Seat], followers: list[Seat]) -> list[Lineup]:
    """Every (leader, follower) pair, leaders outer."""
    return [Lineup.pair(lp, fp) for lp in leaders for fp in followers]


def check_settings(
    leaders: list[Seat], followers: list[Seat], scenarios: list[str], gains: str
) -> None:
    """Builds (and closes) every pair's env on every scenario, so that a bad setting (or two
    seats that cannot share an env) fails with its error before the first episode runs."""
    for lineup in pairs(leaders, followers):
        for sc in scenarios:
            lineup.make_env(1, sc, gains).close()


def team_jobs(
    leaders: list[Seat],
    followers: list[Seat],
    scenarios: list[str],
    seeds: list[int],
    gains: str = DEFAULT_GAINS,
    keep_traces: bool = True,
    replay_seeds: Iterable[int] = (),
) -> list[EpisodeJob]:
    """Every pair on every (scenario, seed), in table order (scenario, seed, leader, follower);
    the first seed of each scenario and every seed of ``replay_seeds`` keep their traces when
    ``keep_traces``."""
    return grid_jobs(pairs(leaders, followers), scenarios, seeds, gains, keep_traces, replay_seeds)


def pairing_rows(
    episodes: list[Episode], leaders: list[Seat], followers: list[Seat]
) -> list[dict[str, Any]]:
    """One row per pair over every scenario and seed: n, mean and 95 % CI of each RMSE, failure
    rate."""
    rows = []
    for lp in leaders:
        for fp in followers:
            name = Lineup.pair(lp, fp).name
            eps = [e for e in episodes if e.policy == name]
            row: dict[str, Any] = {"leader": lp.name, "follower": fp.name, "n": len(eps)}
            for m in METRICS:
                row[f"{m}_mean"], _, row[f"{m}_ci95"] = mean_ci95([e.rmse[m] for e in eps])
            row["failure_rate"] = sum(e.failure is not None for e in eps) / max(len(eps), 1)
            rows.append(row)
    return rows


def pairing_markdown(rows: list[dict[str, Any]], leaders: list[Seat], followers: list[Seat]):
    """The matrices: leaders down, followers across; one table per quantity."""
    cell = {(r["leader"], r["follower"]): r for r in rows}
    out = []
    quantities = [
        *MATRIX,
        ("failure_rate", "failure rate"),
    ]
    for key, title in quantities:
        out.append(f"**{title}** (leader down, follower across)\n")
        out.append("| leader \\ follower | " + " | ".join(f.name for f in followers) + " |")
        out.append("|---|" + "---|" * len(followers))
        for lp in leaders:
            cells = []
            for fp in followers:
                r = cell[(lp.name, fp.name)]
                if key == "failure_rate":
                    cells.append(f"{100 * r[key]:.0f} %")
                else:
                    ci = r[key.replace("_mean", "_ci95")]
                    cells.append(f"{r[key]:.3f} ± {ci:.3f}")
            out.append(f"| {lp.name} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out) + "Means over every scenario and seed, ± the 95 % CI half-width.\n"


def write_pairing(
    episodes: list[Episode], leaders: list[Seat], followers: list[Seat], out: Path
) -> list[dict[str, Any]]:
    """``pairing.csv``, ``pairing.md`` and ``pairing.png`` in ``out``."""
    import csv

    rows = pairing_rows(episodes, leaders, followers)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "pairing.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    (out / "pairing.md").write_text(pairing_markdown(rows, leaders, followers))
    _plot_matrix(rows, leaders, followers, out / "pairing.png")
    return rows


def _plot_matrix(rows, leaders, followers, file: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cell = {(r["leader"], r["follower"]): r for r in rows}
    quantities = [*MATRIX, ("failure_rate", "failure rate")]
    fig, axs = plt.subplots(1, len(quantities), figsize=(4.2 * len(quantities), 3.6))
    for ax, (key, title) in zip(axs, quantities, strict=True):
        grid = np.array([[cell[(lp.name, fp.name)][key] for fp in followers] for lp in leaders])
        im = ax.imshow(grid, cmap="viridis_r")
        ax.set_xticks(range(len(followers)), [f.name for f in followers], rotation=30, fontsize=7)
        ax.set_yticks(range(len(leaders)), [lp.name for lp in leaders], fontsize=7)
        ax.set_xlabel("follower")
        ax.set_ylabel("leader")
        ax.set_title(title, fontsize=9)
        for i in range(len(leaders)):
            for j in range(len(followers)):
                ax.text(j, i, f"{grid[i, j]:.3f}", ha="center", va="center", fontsize=7, color="w")
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    fig.savefig(file, dpi=110)
    plt.close(fig)
