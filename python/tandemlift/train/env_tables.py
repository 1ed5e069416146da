"""The trainers' ``[env]`` and ``[reward]`` tables, generated from the Rust core's keyword table.

Every environment keyword is a field of ``[env]`` with the core's type (its names as a
``Literal``), default and meaning (``_core.env_keywords``), so a config can set whatever the env
takes, and nothing here restates a default or a name list the core holds. The keywords named
``reward_*`` (the shaping terms the core adds to every learned agent's reward) are the fields
of ``[reward]``, without the prefix. A trainer adds only its own fields (``id``, ``n_envs``) and
may choose other defaults for its task (the team trains on ``random``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, Literal

from tandemlift.envs import _keywords
from tandemlift.train.tables import Table

#: The Python type of each kind the core names (``type`` of ``_core.env_keywords``); a box of
#: four numbers is a list in TOML, checked for its length by the core.
_TYPES: dict[str, Any] = {
    "str": str,
    "str | None": str | None,
    "int": int,
    "bool": bool,
    "float": float,
    "float | None": float | None,
    "tuple[float, float, float, float]": tuple[float, ...],
}

#: The prefix of the keywords that make up ``[reward]``.
REWARD_PREFIX = "reward_"


def _field_type(k: Mapping[str, Any]) -> Any:
    if k["choices"] is not None:
        return Literal[tuple(k["choices"])]
    return _TYPES[k["type"]]


def _field(k: Mapping[str, Any], default: Any) -> tuple[str, Any, Any]:
    meta = {"keyword": k, "doc": k["doc"], "unit": k["unit"], "values": _keywords.values_of(k)}
    return k["name"], _field_type(k), dataclasses.field(default=default, metadata=meta)


def _check_ranges(self: Any) -> None:
    """Every number inside its keyword's range, as the core declares it (its unit in the
    message): a config is refused before any training library loads."""
    Table.__post_init__(self)
    for f in dataclasses.fields(self):
        k = f.metadata.get("keyword")
        value = getattr(self, f.name)
        if k is None or k["min"] is None or not isinstance(value, (int, float)):
            continue
        if isinstance(value, bool):
            continue
        lo, hi = k["min"], k["max"]
        inside = math.isfinite(value) and (value >= lo if hi is not None else value > lo)
        inside = inside and (hi is None or value <= hi)
        if not inside:
            unit = "" if k["unit"] in ("", "-") else f" {k['unit']}"
            raise ValueError(
                f"[{self.TABLE}] {f.name}: must be in {_keywords.values_of(k)}, got {value}{unit}"
            )


def _table(name: str, table: str, doc: str, fields: list, **namespace: Any) -> type[Table]:
    """A frozen :class:`Table` dataclass of ``fields`` whose numbers are checked against their
    keywords' ranges, with ``namespace``'s methods and class attributes."""
    return dataclasses.make_dataclass(
        name,
        fields,
        bases=(Table,),
        frozen=True,
        namespace={"TABLE": table, "__doc__": doc, "__post_init__": _check_ranges, **namespace},
    )


class EnvKeywords:
    """A whole config whose env takes its ``[env]`` and ``[reward]`` tables as keywords."""

    def env_kwargs(self) -> dict[str, Any]:
        """Every keyword of the env: ``[env]``'s and ``[reward]``'s."""
        tables: Any = self
        return {**tables.env.env_kwargs(), **tables.reward.env_kwargs()}


def env_table(
    kind: str,
    name: str,
    doc: str,
    own: list[tuple[str, Any, Any]],
    defaults: Mapping[str, Any] | None = None,
) -> type[Table]:
    """The ``[env]`` dataclass of a trainer whose env takes ``kind``'s keywords (``"single"``
    or ``"team"``): its ``own`` fields first (``(name, type, dataclasses.field(...))``), then
    every keyword but the ``reward_*`` ones, each defaulting to ``defaults`` or the core's.
    :meth:`env_kwargs` gives the keywords; ``own`` fields are not among them."""
    defaults = dict(defaults or {})
    keywords = [k for k in _keywords.table(kind) if not k["name"].startswith(REWARD_PREFIX)]
    unknown = set(defaults) - {k["name"] for k in keywords}
    if unknown:
        raise ValueError(f"{name}: defaults for keywords the env does not have: {sorted(unknown)}")
    own_names = tuple(f[0] for f in own)
    fields = [*own, *(_field(k, defaults.get(k["name"], k["default"])) for k in keywords)]

    def env_kwargs(self: Any) -> dict[str, Any]:
        """The environment keywords: every field but the trainer's own."""
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if f.name not in own_names
        }

    return _table(name, "env", doc, fields, env_kwargs=env_kwargs)


def reward_table(kind: str, name: str, doc: str) -> type[Table]:
    """The ``[reward]`` dataclass: the ``reward_*`` keywords without the prefix, with the core's
    defaults (every term off). :meth:`env_kwargs` gives them back as the env's keywords."""
    fields = []
    for k in _keywords.table(kind):
        if k["name"].startswith(REWARD_PREFIX):
            key, tp, f = _field(k, k["default"])
            fields.append((key[len(REWARD_PREFIX) :], tp, f))

    def env_kwargs(self: Any) -> dict[str, Any]:
        """The env keywords of the terms (``reward_<field>``)."""
        return {REWARD_PREFIX + f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    def any_term(self: Any) -> bool:
        """Whether any term is on (a nonzero weight)."""
        return any(
            getattr(self, f.name) != 0.0 for f in dataclasses.fields(self) if "weight" in f.name
        )

    retired = {
        key: f"the eta2 term uses the {key[-2:]} the episode's leader flies with ([env] gains "
        "and the payload's gain rule)"
        for key in ("eta2_k2", "eta2_k3")
    }
    return _table(
        name, "reward", doc, fields, RETIRED=retired, env_kwargs=env_kwargs, any_term=any_term
    )
