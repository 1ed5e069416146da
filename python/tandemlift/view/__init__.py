"""3-D replays of TandemLift runs: ``tandemlift view RUN_DIR [RUN_DIR ...] --out FILE.html``.

:func:`build_replay` reads run folders (:mod:`tandemlift.view.runs`) and writes one
self-contained HTML page (:mod:`tandemlift.view.page`) that replays them on one timeline: the
first run solid, the others ghosted in the same scene, their curves overlaid in the plots.
:func:`save_run` writes a run folder from an env made with ``record_trace=True``.
"""

from __future__ import annotations

from pathlib import Path

from tandemlift.view.page import AssetsMissing, write_page
from tandemlift.view.runs import Run, RunFolderError, load_run, save_run, write_world_json

__all__ = [
    "AssetsMissing",
    "Run",
    "RunFolderError",
    "build_replay",
    "default_label",
    "load_run",
    "save_run",
    "write_world_json",
]


def default_label(run: Run) -> str:
    """A run's name on the page: its folder's name, with scenario and seed when known."""
    m = run.metrics
    parts = [run.folder.name or str(run.folder)]
    known = [
        f"{m['scenario']}" if m.get("scenario") else "",
        f"seed {m['seed']}" if "seed" in m else "",
    ]
    known = [k for k in known if k and k not in parts[0]]
    return " ".join(parts + ([f"({', '.join(known)})"] if known else []))


def build_replay(
    folders: list[Path | str],
    out: Path | str,
    labels: list[str] | None = None,
    title: str | None = None,
) -> int:
    """Writes the replay of the runs in ``folders`` to ``out``; returns its size in bytes.
    Raises :class:`RunFolderError` for a folder that is not a run and :class:`AssetsMissing`
    when the page's script is not built."""
    if not folders:
        raise RunFolderError("no run folder given")
    runs = [load_run(f) for f in folders]
    if labels is None:
        labels = [default_label(r) for r in runs]
    if len(labels) != len(runs):
        raise ValueError(f"{len(labels)} labels for {len(runs)} runs")
    if title is None:
        title = "TandemLift replay: " + " vs ".join(labels)
    return write_page(runs, labels, title, Path(out))
