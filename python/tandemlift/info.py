"""``tandemlift info``: what the Rust core declares about an environment, read from its spec.

``tandemlift info follower --set action_level=ctbr`` prints the keywords (values, units,
ranges) and, for each agent, its action and observation layouts, its info columns and the terms
its reward sums: the ``_core.env_spec`` of that environment, as text or (``--json``) as it is.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from tandemlift import _core
from tandemlift.envs import _keywords

ROLES = ("leader", "follower", "team")


def parse_setting(text: str) -> tuple[str, Any]:
    """``NAME=VALUE`` with VALUE read as JSON where it parses (``3``, ``true``, ``null``,
    ``[1, 2]``), else as a string."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"{text!r}: expected NAME=VALUE")
    try:
        return name, json.loads(value)
    except ValueError:
        return name, value


def spec_of(role: str, settings: list[tuple[str, Any]]) -> dict[str, Any]:
    """The spec of ``role``'s environment with ``settings`` (checked by the core)."""
    try:
        return _core.env_spec(role, **dict(settings))
    except TypeError as exc:  # an unknown keyword or a value of the wrong type
        raise _core.TandemLiftError(str(exc)) from None


def render(spec: dict[str, Any]) -> str:
    """The spec as text: keywords, then each agent."""
    lines = ["keywords:"]
    lines += [f"  {_keywords.describe(k)}" for k in spec["keywords"]]
    for a in spec["agents"]:
        lines.append("")
        lines.append(
            f"agent {a['name']}: role {a['role']}, {a['action_mode']} at {a['action_level']}"
            f", message_size {a['message_size']}"
        )
        lines.append(f"  action ({len(a['action'])}):")
        lines += [f"    {i:>2} {c['name']} [{c['unit']}]" for i, c in enumerate(a["action"])]
        lines.append(f"  observation ({len(a['observation'])}):")
        lines += [
            f"    {i:>2} {c['name']} [{c['unit']}] / {c['scale']} ({c['frame']}): {c['meaning']}"
            for i, c in enumerate(a["observation"])
        ]
        lines.append(f"  info columns: {', '.join(a['info'])}")
        terms = " + ".join(f"{p['coefficient']:g} * {p['key']}" for p in a["reward"])
        lines.append(f"  reward = {terms}")
    lines.append("")
    lines.append(f"info ({len(spec['info'])}): {', '.join(spec['info'])}")
    return "\n".join(lines)


def cmd_info(args: argparse.Namespace) -> int:
    spec = spec_of(args.role, args.set or [])
    print(json.dumps(spec, indent=1) if args.json else render(spec))
    return 0


def add_parser(sub: Any) -> None:
    info = sub.add_parser(
        "info",
        help="what an environment's agents act, observe and are rewarded by (the core's spec)",
    )
    info.add_argument(
        "role", choices=ROLES, help="the env: one learned leader or follower, or the team"
    )
    info.add_argument(
        "--set",
        action="append",
        type=parse_setting,
        metavar="NAME=VALUE",
        help="an env keyword (repeatable), e.g. --set action_level=ctbr",
    )
    info.add_argument("--json", action="store_true", help="the spec as JSON")
    info.set_defaults(func=cmd_info)
