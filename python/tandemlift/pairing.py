"""Pairings of a leader and a follower policy on the two-agent env, ``tandemlift evaluate --team``.

Every (leader, follower) pair given flies every (scenario, seed) of the list in
:class:`~tandemlift.envs.team.TeamParallelEnv`; a player is the paper's baseline or a policy
folder (single-agent or co-trained: a team actor has exactly its role's spaces, so either kind
plays either seat of its role). The episodes are :mod:`tandemlift.evaluate`'s ``Episode`` rows
with the pair's name (``"<leader> + <follower>"``) as their policy, so the tables, plots and the
Ray grid (:mod:`tandemlift.grid`) are the single-agent evaluation's; :func:`write_pairing` adds
the pairing matrix (mean eta2, mean y_e and failure rate per pair).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tandemlift import evaluate as ev
from tandemlift import policy_files as pf
from tandemlift.envs.baseline import BaselineAction

#: The team env keyword of each role's action mode.
_MODE_KEY = {"leader": "leader_action_mode", "follower": "follower_action_mode"}
#: Single-agent env settings that do not exist in the team env (each agent observes through
#: its own stack; the action mode goes to the agent's own keyword).
_NOT_TEAM = ("action_mode", "privileged")
#: The pairing matrix's quantities: (column, title).
MATRIX = (("eta2_mean", "mean eta2 RMSE [rad/s]"), ("y_e_mean", "mean y_e RMSE [m]"))


@dataclass
class Player:
    """One seat of a pair: ``policy`` None is the paper's baseline controller."""

    name: str
    role: str
    policy: pf.Policy | None = None


def load_players(specs: list[str], role: str, trust_pickle: bool = False) -> list[Player]:
    """``baseline`` or a policy folder per spec; names are the folders' (with their parent's
    name where two would clash, as ``leader`` and ``team/leader``)."""
    players = []
    for spec in specs:
        if spec == "baseline":
            players.append(Player("baseline", role))
            continue
        policy = pf.load_trained(Path(spec), role, trust_pickle=trust_pickle)
        players.append(Player(policy.name, role, policy))
    names = [p.name for p in players]
    for p, spec in zip(players, specs, strict=True):
        if p.policy is not None and names.count(p.name) > 1:
            path = Path(spec).resolve()
            p.name = f"{path.parent.name}/{path.name}"
    names = [p.name for p in players]
    if len(set(names)) != len(names):
        raise ValueError(f"{role} names repeat: {names}")
    return players


def pair_name(leader: Player, follower: Player) -> str:
    return f"{leader.name} + {follower.name}"


def team_env_kwargs(leader: Player, follower: Player, scenario: str, gains: str) -> dict[str, Any]:
    """The team env keywords of a pair: each learned player's action mode in its own keyword,
    the other training settings (``action_repeat``, force bounds, ...) shared, which the two
    players must then agree on."""
    kwargs: dict[str, Any] = {}
    owner: dict[str, str] = {}
    for p in (leader, follower):
        if p.policy is None:
            continue
        for key, value in p.policy.env_kwargs.items():
            if key == "action_mode":
                kwargs[_MODE_KEY[p.role]] = value
                continue
            if key in _NOT_TEAM:
                if value:
                    raise ValueError(f"{p.name}: {key}={value!r} has no team-env equivalent")
                continue
            if key in kwargs and kwargs[key] != value:
                raise ValueError(
                    f"{leader.name} and {follower.name} disagree on {key} ({owner[key]}: "
                    f"{kwargs[key]!r}, {p.name}: {value!r}): they cannot share an env"
                )
            kwargs[key], owner[key] = value, p.name
    return {**kwargs, "scenario": scenario, "gains": gains, "record_trace": True}


def _make_env(leader: Player, follower: Player, scenario: str, gains: str):
    from tandemlift.envs import TeamParallelEnv

    return TeamParallelEnv(**team_env_kwargs(leader, follower, scenario, gains))


def check_settings(
    leaders: list[Player], followers: list[Player], scenarios: list[str], gains: str
) -> None:
    """Builds (and closes) every pair's env on every scenario, so that a bad setting fails with
    the Rust core's error before the first episode runs."""
    for lp in leaders:
        for fp in followers:
            for sc in scenarios:
                _make_env(lp, fp, sc, gains).close()


def run_team_episode(
    leader: Player, follower: Player, scenario: str, seed: int, keep_trace: bool, gains: str
) -> ev.Episode:
    env = _make_env(leader, follower, scenario, gains)
    try:
        acts = {p.role: p.policy.make_act(env) for p in (leader, follower) if p.policy}
        still = np.zeros(2, np.float32).view(BaselineAction)
        obs, _ = env.reset(seed=seed)
        while env.agents:
            actions = {a: acts[a](obs[a]) if a in acts else still for a in env.possible_agents}
            obs, *_ = env.step(actions)
        m = env.core.metrics(0)
        trace = env.core.trace(0) if keep_trace else {}
        world = env.core.world(0) if keep_trace else None
    finally:
        env.close()
    return ev.Episode(
        pair_name(leader, follower),
        scenario,
        seed,
        {k: float(m["rmse"][k]) for k in ev.METRICS},
        m.get("failure"),
        float(m["duration"]),
        gains,
        trace,
        m if keep_trace else {},
        world,
    )


@dataclass
class TeamEpisodeJob:
    """One episode of a pairing grid, as a :mod:`tandemlift.grid` job (see ``EpisodeJob``)."""

    leader: Player
    follower: Player
    scenario: str
    seed: int
    keep_trace: bool
    gains: str = ev.DEFAULT_GAINS

    def run(self) -> ev.Episode:
        return run_team_episode(
            self.leader, self.follower, self.scenario, self.seed, self.keep_trace, self.gains
        )

    def label(self) -> str:
        return f"{self.scenario} seed {self.seed} {pair_name(self.leader, self.follower)}"

    def failed(self, error: str) -> ev.Episode:
        """A row that counts as a failure, NaN RMSEs (as ``EpisodeJob.failed``)."""
        return ev.Episode(
            pair_name(self.leader, self.follower),
            self.scenario,
            self.seed,
            {m: math.nan for m in ev.METRICS},
            f"job failed: {error}",
            math.nan,
            self.gains,
        )


def team_jobs(
    leaders: list[Player],
    followers: list[Player],
    scenarios: list[str],
    seeds: list[int],
    gains: str = ev.DEFAULT_GAINS,
    keep_traces: bool = True,
    replay_seeds: Iterable[int] = (),
) -> list[TeamEpisodeJob]:
    """Every pair on every (scenario, seed), in table order (scenario, seed, leader, follower);
    the first seed of each scenario and every seed in ``replay_seeds`` keep their traces when
    ``keep_traces``."""
    replay = set(replay_seeds)
    return [
        TeamEpisodeJob(
            lp, fp, sc, seed, keep_trace=keep_traces and (i == 0 or seed in replay), gains=gains
        )
        for sc in scenarios
        for i, seed in enumerate(seeds)
        for lp in leaders
        for fp in followers
    ]


def pairing_rows(
    episodes: list[ev.Episode], leaders: list[Player], followers: list[Player]
) -> list[dict[str, Any]]:
    """One row per pair over every scenario and seed: n, mean and 95 % CI of each RMSE, failure
    rate."""
    rows = []
    for lp in leaders:
        for fp in followers:
            name = pair_name(lp, fp)
            eps = [e for e in episodes if e.policy == name]
            row: dict[str, Any] = {"leader": lp.name, "follower": fp.name, "n": len(eps)}
            for m in ev.METRICS:
                v = np.array([e.rmse[m] for e in eps], float)
                n = len(v)
                sd = float(v.std(ddof=1)) if n > 1 else 0.0
                row[f"{m}_mean"] = float(v.mean()) if n else math.nan
                row[f"{m}_ci95"] = ev.t_quantile_975(n - 1) * sd / math.sqrt(n) if n > 1 else 0.0
            row["failure_rate"] = sum(e.failure is not None for e in eps) / max(len(eps), 1)
            rows.append(row)
    return rows


def pairing_markdown(rows: list[dict[str, Any]], leaders: list[Player], followers: list[Player]):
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
    episodes: list[ev.Episode], leaders: list[Player], followers: list[Player], out: Path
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
