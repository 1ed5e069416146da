"""Typed TOML configs: a frozen dataclass per table, a dataclass of tables per document.

The trainers' configs (:mod:`tandemlift.train.config`, :mod:`tandemlift.train.team_config`,
:mod:`tandemlift.train.clone_config`) are built from :class:`Table` and :class:`Document`. Every
key is a dataclass field with its type and default; an unknown table, an unknown key, a missing
required key or a value of the wrong type is a ``ValueError`` that names the table and the key
(an integer is accepted for a float; a boolean is not an integer).

Needs only the standard library (and ``tomli`` on Python 3.10).
"""

from __future__ import annotations

import dataclasses
import sys
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, Literal, TypeVar

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, from PyPI (requirements.txt)
    import tomli as tomllib


class Table:
    """Shared by the table dataclasses: type checking on construction, parsing a TOML table."""

    TABLE: ClassVar[str]
    """The TOML table's name, for error messages."""
    MOVED: ClassVar[dict[str, str]] = {}
    """A key this table once had -> where its value goes now (``"[ppo] n_steps"``): such a key
    in a file is an error that names its new place, not an unknown key."""
    RETIRED: ClassVar[dict[str, str]] = {}
    """A key this table once had that has no place now -> why: an error in a config file, and
    left out of a policy folder's record of an earlier training (:meth:`Document.from_record`),
    which says what was trained, not what to train."""

    def __post_init__(self) -> None:
        # Runs on every construction (from_dict, direct, dataclasses.replace): checks each field's
        # type and normalises it (int -> float for float fields, list -> tuple for lists).
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):
            value = _check(getattr(self, f.name), hints[f.name], f"[{self.TABLE}] {f.name}")
            object.__setattr__(self, f.name, value)

    @classmethod
    def from_table(cls, table: Any, record: bool = False) -> Any:
        """Builds the dataclass from one TOML table (a mapping of key to value); a ``record``
        (a training.json's) may hold :attr:`RETIRED` keys, which are left out."""
        if not isinstance(table, Mapping):
            raise ValueError(f"[{cls.TABLE}] must be a table, got {type(table).__name__}")
        if record:
            table = {k: v for k, v in table.items() if k not in cls.RETIRED}
        names = [f.name for f in dataclasses.fields(cls)]
        for key in table:
            if key in cls.RETIRED:
                raise ValueError(f"[{cls.TABLE}] {key}: this key is retired: {cls.RETIRED[key]}")
            if key in cls.MOVED:
                raise ValueError(f"[{cls.TABLE}] {key}: this key is {cls.MOVED[key]}")
            if key not in names:
                raise ValueError(
                    f"unknown key {key!r} in [{cls.TABLE}] (known keys: {', '.join(names)})"
                )
        for key in required_keys(cls):
            if key not in table:
                raise ValueError(f"missing key {key!r} in [{cls.TABLE}]")
        return cls(**table)


def required_keys(cls: type) -> list[str]:
    """The fields of a table dataclass without a default."""
    return [
        f.name
        for f in dataclasses.fields(cls)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]


def _describe(tp: Any) -> str:
    if tp is bool:
        return "a boolean"
    if tp is int:
        return "an integer"
    if tp is float:
        return "a number"
    if tp is str:
        return "a string"
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin is tuple:
        return f"a list of {_describe(args[0]).split(' ', 1)[1]}s"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in args if a is not type(None))
    return str(tp)  # pragma: no cover - every field's type is handled above


def _check(value: Any, tp: Any, where: str) -> Any:
    """``value`` as type ``tp`` (int -> float, list -> tuple), or a ValueError naming ``where``."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    ok = False
    if tp is bool:
        ok = isinstance(value, bool)
    elif tp is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif tp is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        value = float(value) if ok else value
    elif tp is str:
        ok = isinstance(value, str)
    elif origin is Literal:
        # type(a) is type(value): True == 1, but a boolean is not the integer 1 here
        ok = any(type(a) is type(value) and a == value for a in args)
    elif origin is tuple and len(args) == 2 and args[1] is Ellipsis:
        if isinstance(value, (list, tuple)):
            return tuple(_check(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
    elif origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        for a in args:
            if a is not type(None):
                try:
                    return _check(value, a, where)
                except ValueError:
                    pass
    else:  # pragma: no cover - a field of a type this checker does not know
        raise TypeError(f"{where}: unsupported field type {tp!r}")
    if not ok:
        raise ValueError(f"{where}: expected {_describe(tp)}, got {type(value).__name__} {value!r}")
    return value


class Document:
    """Shared by the whole-config dataclasses (one field per table, listed in ``TABLES``):
    parsing a TOML document, type checking the tables, back to plain values."""

    TABLES: ClassVar[dict[str, type[Table]]]
    """Table name -> its dataclass, in the order ``to_dict`` writes them."""

    def __post_init__(self) -> None:
        for name, cls in self.TABLES.items():
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"[{name}]: expected {cls.__name__}, got {getattr(self, name)!r}")

    @classmethod
    def from_record(cls: type[D], d: Mapping[str, Any]) -> D:
        """From the config a ``training.json`` recorded (:meth:`from_dict`, its retired keys
        left out)."""
        return cls.from_dict(d, record=True)

    @classmethod
    def from_dict(cls: type[D], d: Mapping[str, Any], record: bool = False) -> D:
        """From a parsed TOML document (``record``: the config recorded in a
        ``training.json``, see :meth:`from_record`)."""
        if not isinstance(d, Mapping):
            raise ValueError(f"a config must be a table, got {type(d).__name__}")
        for name in d:
            if name not in cls.TABLES:
                known = ", ".join(f"[{t}]" for t in cls.TABLES)
                raise ValueError(f"unknown table [{name}] (known tables: {known})")
        # the tables given first: a key of one that moved to a missing table names its place
        tables = {
            name: cls.TABLES[name].from_table(d[name], record) for name in cls.TABLES if name in d
        }
        for name, table_cls in cls.TABLES.items():
            if name in tables:
                continue
            if required_keys(table_cls):
                raise ValueError(f"missing table [{name}]")
            tables[name] = table_cls()
        return cls(**{name: tables[name] for name in cls.TABLES})

    @classmethod
    def from_toml(cls: type[D], path: str | Path) -> D:
        """Reads a TOML config file; a ``ValueError`` (syntax or content) names the file."""
        with open(path, "rb") as f:
            try:
                return cls.from_dict(tomllib.load(f))
            except ValueError as e:  # tomllib.TOMLDecodeError is a ValueError too
                raise ValueError(f"{path}: {e}") from e

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Every table with every key (defaults included) as plain JSON values: tuples become
        lists, an unset optional value is ``None``. ``from_dict(to_dict())`` gives it back."""
        out: dict[str, dict[str, Any]] = {}
        for name in self.TABLES:
            table = getattr(self, name)
            out[name] = {}
            for f in dataclasses.fields(table):
                v = getattr(table, f.name)
                out[name][f.name] = list(v) if isinstance(v, tuple) else v
        return out


D = TypeVar("D", bound=Document)
