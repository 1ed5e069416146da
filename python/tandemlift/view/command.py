"""The command-line side of the replays: ``tandemlift view`` and ``tandemlift evaluate
--replay``. :mod:`tandemlift.cli` registers the options with :func:`add_view_parser` and
:func:`add_replay_option` and calls :func:`cmd_view` and :func:`write_replays`."""

from __future__ import annotations

import argparse
import os
import re
from pathlib import Path
from typing import Any


def _html_out(text: str) -> Path:
    """``--out``: a file to write (its folder is made), not an existing folder."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty name; give a file name (e.g. replay.html)")
    path = Path(text)
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder; give a file name (replay.html)")
    probe = path.parent
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(f"{text!r}: cannot write under {str(probe)!r}")
    return path


def add_view_parser(sub: Any, func: Any) -> None:
    """Registers ``tandemlift view`` on the command line's subparsers."""
    p = sub.add_parser(
        "view",
        help="write a 3-D replay page (one offline HTML file) of one or more run folders",
        description="One self-contained HTML file replaying run folders (from `tandemlift run`, "
        "`evaluate --replay` or tandemlift.view.save_run) on one timeline: the first run solid, "
        "the others ghosted in the same scene, their curves in the same plots.",
    )
    p.add_argument("runs", nargs="+", metavar="RUN_DIR", help="a run folder (trace.csv, ...)")
    p.add_argument("--out", required=True, type=_html_out, help="the HTML file to write")
    p.add_argument(
        "--label",
        action="append",
        default=None,
        help="a run's name on the page, once per RUN_DIR in order (default: its folder, scenario "
        "and seed)",
    )
    p.add_argument("--title", default=None, help="the page's title (UTF-8 text)")
    p.set_defaults(func=func)


def cmd_view(args: argparse.Namespace, error: type[Exception]) -> int:
    """``tandemlift view``; a bad folder or a missing page script raises ``error`` (one line)."""
    from tandemlift import view

    if args.label is not None and len(args.label) != len(args.runs):
        raise error(f"{len(args.label)} --label for {len(args.runs)} run folders: give one each")
    try:
        size = view.build_replay(args.runs, args.out, labels=args.label, title=args.title)
    except (ValueError, view.AssetsMissing) as exc:  # RunFolderError is a ValueError
        raise error(str(exc)) from None
    print(f"wrote {args.out} ({size / 1e6:.1f} MB, {len(args.runs)} run(s))")
    return 0


def add_replay_option(parser: argparse.ArgumentParser, seed_list: Any) -> None:
    """Registers ``evaluate --replay SEEDS``; ``seed_list`` parses ``LO-HI`` and ``S1,S2``."""

    def seeds(text: str) -> list[int]:
        # One number is that seed (in --seeds it would be a count): read as the list "S,S".
        s = text.strip()
        return seed_list(f"{s},{s}")[:1] if s.isdigit() else seed_list(text)

    parser.add_argument(
        "--replay",
        type=seeds,
        default=[],
        metavar="SEEDS",
        help="also write, for each scenario and each of these seeds (S, S1,S2,... or LO-HI; "
        "each among --seeds), every policy's run folder and one replay page of them all on one "
        "timeline: OUT/replays/SCENARIO-seedN.html (see `tandemlift view`)",
    )


def check_replay_seeds(replay: list[int], seeds: list[int], error: type[Exception]) -> None:
    """Every ``--replay`` seed must be one the evaluation flies."""
    extra = sorted(set(replay) - set(seeds))
    if extra:
        raise error(
            f"--replay seed(s) {extra} are not among --seeds, so there is nothing to replay"
        )


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.+-]+", "_", text).strip("_") or "run"


def write_replays(episodes: list, out: Path, seeds: list[int]) -> list[Path]:
    """For every (scenario, seed in ``seeds``) the episodes' run folders
    (``OUT/replays/SCENARIO-seedN/POLICY/``) and their replay page (``...-seedN.html``);
    episodes without a trace (a failed job) are left out. Returns the pages written."""
    from tandemlift import view

    wanted = set(seeds)
    groups: dict[tuple[str, int], list] = {}
    for e in episodes:
        if e.seed in wanted and e.trace:
            groups.setdefault((e.scenario, e.seed), []).append(e)
    pages = []
    for (scenario, seed), eps in groups.items():
        base = out / "replays" / f"{_slug(scenario)}-seed{seed}"
        folders, labels = [], []
        for e in eps:
            metrics = dict(e.metrics) if e.metrics else {}
            metrics.setdefault("rmse", e.rmse)
            metrics.setdefault("failure", e.failure)
            metrics.setdefault("duration", e.duration)
            metrics.update(scenario=scenario, seed=seed, gains=e.gains, policy=e.policy)
            folder = base / _slug(e.policy)
            folders.append(view.save_run(folder, e.trace, metrics, e.world, e.scene))
            labels.append(e.policy)
        page = base.with_suffix(".html")
        title = f"TandemLift replay: {scenario} seed {seed}: " + " vs ".join(labels)
        size = view.build_replay(folders, page, labels=labels, title=title)
        print(f"wrote {page} ({size / 1e6:.1f} MB)")
        pages.append(page)
    return pages
