"""What a training run records about itself: the command, versions, git state and the curve.

Every trainer (:mod:`tandemlift.train.ppo`, :mod:`tandemlift.train.clone`,
:mod:`tandemlift.train.team`) writes its ``training.json`` from a :class:`RunRecord` and its
``curve.png`` with :func:`save_curve_png`.
"""

from __future__ import annotations

import importlib
import platform
import shlex
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import tandemlift


def versions(*libraries: str) -> dict[str, str]:
    """Versions of Python and of the libraries a run depends on: tandemlift, ``libraries`` (the
    trainer's own, by module name), torch, gymnasium and numpy."""
    out = {"tandemlift": tandemlift.__version__, "python": platform.python_version()}
    for name in (*libraries, "torch", "gymnasium", "numpy"):
        out[name] = str(importlib.import_module(name).__version__)
    return out


def _git(repo: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(
            ["git", *args], cwd=repo, capture_output=True, text=True, timeout=30, check=True
        )
    except (OSError, subprocess.SubprocessError):  # no git, not a repository, ...
        return None
    return done.stdout


def git_state(repo: Path) -> tuple[str | None, bool | None]:
    """``(commit, dirty)`` of the repository holding ``repo``: ``git rev-parse HEAD`` and whether
    tracked files differ from it or untracked (non-ignored) files exist; ``None`` where git cannot
    tell. Never raises."""
    head = _git(repo, "rev-parse", "HEAD")
    if not head or not head.strip():
        return None, None
    status = _git(repo, "status", "--porcelain")
    return head.strip(), None if status is None else bool(status.strip())


def command_line(module: str, argv: list[str] | None) -> str:
    """The command that reruns a training: ``python -m module`` with ``argv`` (``None``: this
    process's own arguments, when the trainer runs as ``python -m``)."""
    words = sys.argv[1:] if argv is None else argv
    return " ".join(["python", "-m", module, *(shlex.quote(str(a)) for a in words)])


class RunRecord:
    """The run's record, started before training: the command, the config file, the versions
    of ``libraries`` and the git state of the repository holding the config file (its data:
    the configs, scenarios and warm-start folders it names)."""

    def __init__(self, command: str, config_file: str | Path, libraries: tuple[str, ...]) -> None:
        self.command = command
        self.config_file = str(config_file)
        self.libraries = libraries
        self.git_commit, self.git_dirty = git_state(Path(config_file).resolve().parent)

    def fields(
        self,
        *,
        seed: int,
        total_timesteps: int,
        wall_seconds: float | None,
        curve: list[dict[str, Any]],
        **extra: Any,
    ) -> dict[str, Any]:
        """``training.json``'s fields: the command and config file, ``extra`` (the trainer's
        own: its config, ...), then the seed, budget, wall time, curve, versions and git state."""
        per_second = None
        if wall_seconds is not None and wall_seconds > 0:
            per_second = total_timesteps / wall_seconds
        return {
            "command": self.command,
            "config_file": self.config_file,
            **extra,
            "seed": seed,
            "total_timesteps": total_timesteps,
            "wall_seconds": wall_seconds,
            "steps_per_second": per_second,
            "curve": curve,
            "versions": versions(*self.libraries),
            "git_commit": self.git_commit,
            "git_dirty": self.git_dirty,
        }


def save_curve_png(
    curve: list[dict[str, Any]],
    path: Path,
    title: str,
    series: Mapping[str, str],
    xlabel: str = "timesteps",
    ylabel: str = "mean episode return",
) -> None:
    """``curve.png``: each of ``series`` (legend label -> the curve points' key) against the
    points' ``timesteps``; a single series gets no legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    if curve:
        for label, key in series.items():
            ax.plot([c["timesteps"] for c in curve], [c[key] for c in curve], label=label)
        if len(series) > 1:
            ax.legend(fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
