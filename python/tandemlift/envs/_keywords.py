"""What the Rust core declares about the environments: their keywords and their agents.

``_core.env_keywords(kind)`` is the only place the keywords, their defaults, units, ranges and
meanings are written down, and ``_core.NativeVecEnv`` checks every value; ``_core.env_spec`` and
``NativeVecEnv.spec()`` are the only places each agent's action, observation, info columns and
reward terms are described. Every env class takes its signature from :func:`with_keywords`
(``inspect.signature`` and ``help`` show every keyword with its Rust default) and passes the
values on unchecked (:func:`collect`); ``tests/test_envs.py`` checks each class's signature
against the core's table.
"""

from __future__ import annotations

import functools
import inspect
import warnings
from collections.abc import Callable, Mapping
from typing import Any

from tandemlift import _core

#: ``{name, default, type, doc, unit, choices, min, max}`` of every single-agent keyword, in the
#: Rust core's order.
KEYWORDS: tuple[dict[str, Any], ...] = tuple(_core.env_keywords("single"))
#: The keywords' names, in order.
NAMES: tuple[str, ...] = tuple(k["name"] for k in KEYWORDS)
#: Keyword name -> default.
DEFAULTS: dict[str, Any] = {k["name"]: k["default"] for k in KEYWORDS}

#: The team environments' keywords (``_core.env_keywords("team")``), as :data:`KEYWORDS`.
TEAM_KEYWORDS: tuple[dict[str, Any], ...] = tuple(_core.env_keywords("team"))
#: Team keyword name -> default.
TEAM_DEFAULTS: dict[str, Any] = {k["name"]: k["default"] for k in TEAM_KEYWORDS}

_TABLES = {"single": KEYWORDS, "team": TEAM_KEYWORDS}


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


def table(kind: str) -> tuple[dict[str, Any], ...]:
    """The keyword table of ``kind``: ``"single"`` or ``"team"``."""
    return _TABLES[kind]


def parameters(kind: str) -> list[inspect.Parameter]:
    """The keyword-only parameters of ``kind``'s keywords with their Rust defaults and types."""
    return [
        inspect.Parameter(
            k["name"], inspect.Parameter.KEYWORD_ONLY, default=k["default"], annotation=k["type"]
        )
        for k in table(kind)
    ]


def with_keywords(kind: str, *leading: inspect.Parameter) -> Callable:
    """Gives an ``__init__(self, <leading>, **keywords)`` the signature that spells out every
    keyword of ``kind`` with its Rust default after ``leading``, so that ``inspect.signature``,
    ``help`` and IDEs show them; an unknown keyword is a ``TypeError``, as for any function."""

    def wrap(init: Callable) -> Callable:
        self_param = inspect.Parameter("self", inspect.Parameter.POSITIONAL_OR_KEYWORD)
        signature = inspect.Signature([self_param, *leading, *parameters(kind)])

        @functools.wraps(init)
        def checked(self: Any, *args: Any, **kwargs: Any) -> None:
            try:
                bound = signature.bind(self, *args, **kwargs)
            except TypeError as exc:
                raise TypeError(f"{type(self).__name__}(): {exc}") from None
            init(*bound.args, **bound.kwargs)

        checked.__signature__ = signature  # type: ignore[attr-defined]
        return checked

    return wrap


#: The default of a :func:`leading` parameter that has none.
REQUIRED = inspect.Parameter.empty


def leading(*specs: tuple[str, Any]) -> list[inspect.Parameter]:
    """Positional-or-keyword parameters ``(name, default)`` (:data:`REQUIRED` for none) that
    come before the keywords."""
    return [
        inspect.Parameter(name, inspect.Parameter.POSITIONAL_OR_KEYWORD, default=default)
        for name, default in specs
    ]


def collect(values: Mapping[str, Any], kind: str = "single") -> dict[str, Any]:
    """``kind``'s keywords out of ``values`` (the keywords an ``__init__`` was given), each
    defaulted from the core's table, for ``_core.NativeVecEnv``, which checks them; a
    deprecated one set warns."""
    warn_deprecated(values, stacklevel=4)
    return {k["name"]: values.get(k["name"], k["default"]) for k in table(kind)}


def values_of(k: Mapping[str, Any]) -> str:
    """What keyword ``k`` takes beyond its type, as the docs write it: its names, its range in
    its unit, or ``-``."""
    unit = "" if k["unit"] in ("", "-") else f" {k['unit']}"
    if k["choices"] is not None:
        return ", ".join(f"`{c}`" for c in k["choices"])
    if k["min"] is not None and k["max"] is not None:
        return f"[{k['min']:g}, {k['max']:g}]{unit}"
    if k["min"] is not None:
        return f"> {k['min']:g}{unit}"
    return f"-{unit and ' [' + unit.strip() + ']'}"


def describe(k: Mapping[str, Any]) -> str:
    """One line of a keyword table: name, default (or an env's value), values and meaning."""
    label = "default" if "default" in k else "value"
    return f"{k['name']} ({label} {k[label]!r}; {values_of(k)}): {k['doc']}"


@functools.cache
def default_spec(role: str, action_level: str = "payload_force") -> dict[str, Any]:
    """The spec of ``role``'s environment (``"leader"``, ``"follower"`` or ``"team"``) at its
    defaults, with a single agent's ``action_level`` (``_core.env_spec``): what the docs are
    generated from."""
    if role == "team":
        return _core.env_spec("team")
    return _core.env_spec(role, action_level=action_level)


def observation_names(agent: Mapping[str, Any]) -> tuple[str, ...]:
    """The names of an agent spec's observation components, in vector order."""
    return tuple(c["name"] for c in agent["observation"])
