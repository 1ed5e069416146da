"""What the Rust core says about the environments: their keywords and their observations.

``_core.env_keywords()`` is the only place the keywords, their defaults and their meanings are
written down, and ``_core.NativeVecEnv`` checks every value; ``_core.observation_layout(role)``
is the only place the observation components are described. The env classes spell the keywords
out in their signatures with the defaults taken from :data:`DEFAULTS` and pass them on unchecked
(:func:`collect`); ``tests/test_envs.py`` checks that the signatures match this table.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

from tandemlift import _core

#: ``{name, default, doc}`` of every keyword, in the Rust core's order.
KEYWORDS: tuple[dict[str, Any], ...] = tuple(_core.env_keywords())
#: The keywords' names, in order.
NAMES: tuple[str, ...] = tuple(k["name"] for k in KEYWORDS)
#: Keyword name -> default.
DEFAULTS: dict[str, Any] = {k["name"]: k["default"] for k in KEYWORDS}


#: The team environments' keywords (``_core.team_env_keywords()``): those above but
#: ``action_mode`` and ``privileged``, plus one action mode per agent.
TEAM_KEYWORDS: tuple[dict[str, Any], ...] = tuple(_core.team_env_keywords())
#: Team keyword name -> default.
TEAM_DEFAULTS: dict[str, Any] = {k["name"]: k["default"] for k in TEAM_KEYWORDS}


#: Keywords that still work in this version, and the one spelling that replaces them: a task file
#: that extends the scenario (``tasks/scenarios/README.md``) passed as ``scenario=``.
DEPRECATED = {
    "scenario_file": (
        "scenario_file= is deprecated: write a task file whose first line is "
        '`extends = ["SCENARIO", "{value}"]` (the scenario, then the world overlay) and '
        'pass it as scenario="that_file.toml"'
    ),
    "disturbance": (
        'disturbance= is deprecated: write a task file `extends = "SCENARIO"` with the '
        "[disturbance] table you want (the paper's rows are in tasks/scenarios/noise1.toml to "
        'noise3.toml) and pass it as scenario="that_file.toml"'
    ),
}


def warn_deprecated(values: Mapping[str, Any], stacklevel: int = 3) -> None:
    """A ``DeprecationWarning`` for each deprecated keyword of ``values`` that is set, showing
    the new spelling."""
    for name, message in DEPRECATED.items():
        value = values.get(name)
        if value is not None:
            warnings.warn(message.format(value=value), DeprecationWarning, stacklevel=stacklevel)


def collect(values: Mapping[str, Any]) -> dict[str, Any]:
    """The env keywords out of ``values`` (an ``__init__``'s ``locals()``), for
    ``_core.NativeVecEnv``, which checks them; a deprecated one set warns."""
    warn_deprecated(values, stacklevel=4)
    return {name: values[name] for name in NAMES}


def observation_layout(
    role: str, level: str = "payload_force", message_size: int = 0
) -> list[dict[str, str]]:
    """``{name, meaning, unit, scale, frame}`` of every observation component of ``role``
    acting at action level ``level`` (below ``payload_force`` the flight components follow; in
    a team with a learned channel of ``message_size`` numbers, the other agent's last message
    and its age follow)."""
    return list(_core.observation_layout(role, level, message_size))


def obs_names(role: str, dim: int, level: str = "payload_force") -> tuple[str, ...]:
    """The names of ``role``'s observation components at ``level``, checked against the
    observation space's length ``dim``."""
    names = tuple(c["name"] for c in observation_layout(role, level))
    if len(names) != dim:
        raise RuntimeError(
            f"the Rust core describes {len(names)} observation components for the {role} "
            f"but its observations have {dim}"
        )
    return names
