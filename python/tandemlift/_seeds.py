"""Seeds: the one Python-side check of every seed TandemLift takes (env resets, the SB3 env's
``seed()``, ``run_baseline``, the command line's ``--seed`` and ``--seeds``).

Every seed of TandemLift is a u64: an int in [0, 2**64). A non-int (a bool included) is a
``TypeError``; an int outside the range is an ``InvalidArgumentError`` (a ``TandemLiftError`` and
a ``ValueError``) naming the seed. The Rust core checks every seed it is given again and stays the
final word; this module exists so that the errors name what Rust cannot see: which entry of a
list, or that ``seed + i`` of the last sub-env leaves the range.
"""

from __future__ import annotations

import operator
from typing import Any

import numpy as np

from tandemlift import _core

#: Every seed is below this: seeds are u64.
SEED_LIMIT = 2**64


def _invalid(name: str, reason: str) -> _core.InvalidArgumentError:
    # The Rust core's message shape: "invalid argument `name`: reason".
    return _core.InvalidArgumentError(f"invalid argument `{name}`: {reason}")


def check_seed(value: Any, name: str = "seed") -> int:
    """``value`` as a Python int in [0, 2**64): ints and numpy integers pass, a bool (Python's or
    numpy's) or any other type is a ``TypeError``, an int outside the range an
    ``InvalidArgumentError`` naming ``name``."""
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be an int in [0, 2**64), got bool")
    try:
        seed = operator.index(value)
    except TypeError:
        raise TypeError(
            f"{name} must be an int in [0, 2**64), got {type(value).__name__}"
        ) from None
    if not 0 <= seed < SEED_LIMIT:
        raise _invalid(name, f"must be an integer in [0, 2**64) (seeds are u64), got {seed}")
    return seed


def seed_list(seed: Any, n: int) -> list[int | None]:
    """One seed (or None) for each of ``n`` sub-envs: ``seed + i`` for an int (so
    ``seed + n - 1`` must be below 2**64), a list's (tuple's, 1-D array's) own entries (ints or
    None), or None for every sub-env when ``seed`` is None. A list of the wrong length is passed
    on as is: the Rust core refuses it, naming ``seeds``."""
    if seed is None:
        return [None] * n
    if isinstance(seed, (list, tuple, np.ndarray)):
        if isinstance(seed, np.ndarray) and seed.ndim != 1:
            raise _invalid("seed", f"a seed array must be 1-D, got shape {seed.shape}")
        return [None if s is None else check_seed(s, f"seed[{i}]") for i, s in enumerate(seed)]
    try:
        s = check_seed(seed)
    except TypeError:
        raise TypeError(
            "seed must be an int in [0, 2**64), a list with one int or None per sub-env, or "
            f"None, got {type(seed).__name__}"
        ) from None
    if s + n - 1 >= SEED_LIMIT:
        raise _invalid(
            "seed",
            f"sub-env i is seeded seed + i, so seed + num_envs - 1 must be < 2**64 "
            f"(seeds are u64), got seed = {s} with num_envs = {n}",
        )
    return [s + i for i in range(n)]
