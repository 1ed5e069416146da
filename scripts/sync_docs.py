"""Writes the numbers the docs quote from the Rust core into the docs, between marker comments.

The reward terms (``tasks/src/rl/reward.rs``) and the action levels' ranges
(``tasks/src/rl/action.rs``) into ``README.md``, and the failure-limit defaults
(``tasks/src/scenarios/mod.rs``, ``FailureLimits``) into ``tasks/scenarios/README.md``: each
block sits between ``<!-- generated: NAME -->`` and ``<!-- end: NAME -->`` and is rewritten
from ``tandemlift._core``. ``--check`` writes nothing and exits 1 naming every block that is out
of date (``tests/test_docs.py`` runs it), so a changed weight cannot leave a stale table::

    .venv/bin/python scripts/sync_docs.py          # rewrite the blocks
    .venv/bin/python scripts/sync_docs.py --check  # exit 1 if one is stale
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from tandemlift import _core
from tandemlift.envs._docs import REWARD_MEANINGS, level_table, number, table

ROOT = Path(__file__).resolve().parent.parent


def reward_table() -> str:
    rows = [
        (
            f"`{t['key']}`",
            number(t["weight"]),
            f"`{t['error']}`",
            f"{number(t['width'])} {t['unit']}",
            REWARD_MEANINGS[t["key"]],
        )
        for t in _core.reward_terms()
    ]
    return table(["term", "weight", "error e^2", "width w", "what it weighs"], rows)


def failure_limits_table() -> str:
    lim = _core.failure_limits()
    rows = [
        (
            "`max_tracking_error`",
            number(lim["max_tracking_error"]),
            "m",
            "c2's distance from its reference",
        ),
        ("`max_slack_time`", number(lim["max_slack_time"]), "s", "a cable slack without a break"),
        ("`max_tilt_deg`", number(lim["max_tilt_deg"]), "deg", "a thrust axis from vertical"),
    ]
    return table(["key", "default", "unit", "the run fails past"], rows)


#: (file, block name, its text).
BLOCKS = [
    ("README.md", "reward-terms", reward_table),
    ("README.md", "action-levels", level_table),
    ("tasks/scenarios/README.md", "failure-limits", failure_limits_table),
]


def synced(text: str, name: str, body: str) -> str:
    pattern = re.compile(
        rf"(<!-- generated: {name} -->\n).*?(<!-- end: {name} -->)", flags=re.DOTALL
    )
    if not pattern.search(text):
        raise SystemExit(f"sync_docs: no block `{name}` (<!-- generated: {name} --> ... )")
    return pattern.sub(lambda m: m.group(1) + body.rstrip("\n") + "\n" + m.group(2), text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 if stale")
    args = parser.parse_args(argv)
    stale = []
    for rel, name, make in BLOCKS:
        path = ROOT / rel
        text = path.read_text()
        new = synced(text, name, make())
        if new != text:
            stale.append(f"{rel}: block `{name}`")
            if not args.check:
                path.write_text(new)
    if args.check and stale:
        print("out of date (run scripts/sync_docs.py): " + "; ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
