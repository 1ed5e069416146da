"""The native batch every env class wraps, and what the classes share around it.

:class:`Batch` owns a ``_core.NativeVecEnv`` and its preallocated result arrays. Rust checks the
env keywords, the role, the batch size and the actions' values; this module checks only what
Rust does not see: the ``render_mode``, that a sub-env count is an int, the actions' dtype and
shape, and the seeds.
"""

from __future__ import annotations

import secrets
from typing import Any

import numpy as np
from gymnasium import spaces

from tandemlift import _core, render

#: Column names of the batch's info table (baseline_action_x, baseline_action_y last).
INFO_KEYS: tuple[str, ...] = tuple(_core.NativeVecEnv.info_keys())
_INDEX = {k: i for i, k in enumerate(INFO_KEYS)}
#: The per-env scalars of ``info`` (every column but the baseline action).
SCALAR_INFO: tuple[str, ...] = tuple(k for k in INFO_KEYS if not k.startswith("baseline_action"))


def _columns(keys: list[str]) -> slice | list[int]:
    """Column indices of ``keys``; a slice when they are adjacent and in order (a view, not a
    copy, on indexing)."""
    cols = [_INDEX[k] for k in keys]
    if cols == list(range(cols[0], cols[0] + len(cols))):
        return slice(cols[0], cols[0] + len(cols))
    return cols


_SCALAR_COLS = _columns(list(SCALAR_INFO))
_BASELINE_COLS = _columns(["baseline_action_x", "baseline_action_y"])
_RENDER_SIZE = 400


class BaselineAction(np.ndarray):
    """An action array that tells the env to fly the baseline controller (see
    :func:`tandemlift.envs.baseline_policy`)."""


def check_render_mode(render_mode: str | None) -> None:
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode={render_mode!r}: expected None or 'rgb_array'")


def check_count(name: str, value: Any) -> int:
    """A sub-env count as an int. Rust refuses 0; a bool or a negative number never reaches it
    (a bool would pass as 1, a negative int fails the conversion to an unsigned one)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    if value < 0:
        raise ValueError(f"{name} must be at least 1, got {value}")
    return int(value)


def check_actions(actions: Any, n: int) -> tuple[np.ndarray, bool]:
    """(n, 2) float32 actions and whether they stand for the baseline. Dtype and shape are
    checked here; NaN and inf are caught by the Rust core's scan, which raises ValueError."""
    baseline = isinstance(actions, BaselineAction)
    if (
        type(actions) is np.ndarray
        and actions.dtype == np.float32
        and actions.shape == (n, 2)
        and actions.flags.c_contiguous
    ):
        # The common case (a policy's batch) goes to Rust as is.
        return actions, False
    a = np.asarray(actions)
    if not (np.issubdtype(a.dtype, np.floating)):
        raise TypeError(f"actions must be floating point (float32), got dtype {a.dtype}")
    if a.size != 2 * n or a.shape not in ((2,), (n, 2)) or (a.shape == (2,) and n != 1):
        want = "(2,)" if n == 1 else f"({n}, 2)"
        raise ValueError(f"actions must have shape {want}, got {a.shape}")
    return np.ascontiguousarray(a.reshape(n, 2), dtype=np.float32), baseline


def seed_list(seed: int | list[int | None] | None, n: int) -> list[int | None]:
    """One seed (or None) per sub-env: ``seed + i``, or a list's entries."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        if seed < 0:
            raise ValueError(f"seed must be non-negative, got {seed}")
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"{len(seeds)} seeds for {n} envs")
    for s in seeds:
        if s is not None and (not isinstance(s, (int, np.integer)) or s < 0):
            raise ValueError(f"seeds must be non-negative ints or None, got {s!r}")
    return [None if s is None else int(s) for s in seeds]


class Batch:
    """The Rust batch with its preallocated result arrays."""

    def __init__(self, n: int, role: str, autoreset: str, keywords: dict[str, Any]):
        self.core = _core.NativeVecEnv(
            n, role, autoreset=autoreset, entropy=secrets.randbits(63), **keywords
        )
        d = self.core.obs_dim
        self.n = n
        self.obs = np.zeros((n, d), np.float32)
        self.rewards = np.zeros(n, np.float64)
        self.terminated = np.zeros(n, np.bool_)
        self.truncated = np.zeros(n, np.bool_)
        self.info = np.zeros((n, len(INFO_KEYS)), np.float64)
        self.same_step = autoreset == "same_step"
        self.final_obs = np.zeros((n, d), np.float32) if self.same_step else None
        self.autoreset = np.zeros(n, np.bool_) if self.same_step else None
        self.ended: list[tuple[int, str]] = []

    def observation_space(self) -> spaces.Box:
        """One sub-env's observation space."""
        lim = self.core.obs_limit
        return spaces.Box(-lim, lim, (self.core.obs_dim,), np.float32)

    def action_space(self) -> spaces.Box:
        """One sub-env's action space."""
        return spaces.Box(-1.0, 1.0, (self.core.action_dim,), np.float32)

    def render_fps(self) -> int:
        return round(1.0 / self.core.step_seconds)

    def reset(self, seeds: list[int | None], mask: np.ndarray | None = None) -> None:
        m = None if mask is None else [bool(v) for v in mask]
        self.core.reset(seeds, self.obs, self.info, m)

    def step(self, actions: Any) -> None:
        a, baseline = check_actions(actions, self.n)
        self.ended = self.core.step(
            a,
            baseline,
            self.obs,
            self.rewards,
            self.terminated,
            self.truncated,
            self.info,
            self.final_obs,
            self.autoreset,
        )

    def info_value(self, i: int, key: str) -> float:
        """Sub-env ``i``'s value of info column ``key``."""
        return float(self.info[i, _INDEX[key]])

    def info_row(self, i: int) -> dict[str, Any]:
        """Sub-env ``i``'s info: every scalar column as a float, ``baseline_action`` (2,)."""
        row = self.info[i]
        out: dict[str, Any] = dict(zip(SCALAR_INFO, row[_SCALAR_COLS].tolist(), strict=True))
        out["baseline_action"] = row[_BASELINE_COLS].astype(np.float32)
        return out

    def info_columns(self) -> dict[str, np.ndarray]:
        """Every scalar column as an (N,) array, ``baseline_action`` as (N, 2) float32."""
        # One copy for every key: each value is a contiguous row of the (columns, N) table.
        cols = self.info[:, _SCALAR_COLS].T.copy()
        out: dict[str, np.ndarray] = dict(zip(SCALAR_INFO, cols, strict=True))
        out["baseline_action"] = self.info[:, _BASELINE_COLS].astype(np.float32, order="C")
        return out


class Renderer:
    """Reference path and c2 trail of one sub-env, drawn by :mod:`tandemlift.render`."""

    def __init__(self) -> None:
        self.path: np.ndarray | None = None
        self.trail: list[tuple[float, float]] = []

    def restart(self, core: Any, i: int) -> None:
        self.path = core.reference_path(i, 400)
        self.trail = []
        self.record(core, i)

    def record(self, core: Any, i: int) -> None:
        c2 = core.render_state(i)["c2"]
        self.trail.append((c2[0], c2[1]))

    def frame(self, core: Any, i: int) -> np.ndarray:
        return render.draw(
            core.render_state(i), self.path, np.asarray(self.trail), size=_RENDER_SIZE
        )


def native_batch(env: Any) -> Batch:
    """The :class:`Batch` of a TandemLift env, vector env or SB3 vec env, possibly wrapped."""
    target = getattr(env, "unwrapped", env)
    batch = getattr(target, "_batch", None)
    if batch is None:
        raise TypeError(f"{type(env).__name__} is not (a wrapper of) a TandemLift env")
    return batch
