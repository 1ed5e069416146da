"""Why an episode ended: the codes of ``info["end_reason"]`` and their text.

Every TandemLift env reports, at every step, ``info["end_reason"]``: an int, 0 while the episode
runs, else the code of why it ended. The codes are defined once, in the Rust core
(``tasks/src/rl/ending.rs``), and read here through ``_core.end_reasons()``:
:data:`END_REASONS` is the table, :func:`end_reason` gives a code's name. The closed loop's full
message (with the time and the quantities, e.g. ``"diverged: c2 is 5.01 m from its reference at
t = 6.12 s"``) stays available as text beside the numbers: ``env.end_message`` of the single and
parallel envs, ``env.end_messages`` (``{index: message}``) of the vector envs, for the last step.
"""

from __future__ import annotations

from typing import Any

from tandemlift import _core

__all__ = ["END_REASONS", "end_reason"]

#: ``{code, name, outcome, meaning}`` of every end reason, in code order (``END_REASONS[c]``
#: is code ``c``); ``outcome`` is ``"running"``, ``"truncated"`` or ``"terminated"``.
END_REASONS: tuple[dict[str, Any], ...] = tuple(_core.end_reasons())


def end_reason(code: Any) -> str:
    """The name of end-reason ``code`` (``info["end_reason"]``): ``"running"`` for 0,
    ``"time_limit"``, ``"crash"``, ... (:data:`END_REASONS` has their meanings). Accepts an int
    or an integral number (a numpy or torch scalar, a float such as ``3.0``); anything else, or
    a code outside the table, raises ``ValueError``."""
    try:
        value = float(code)
    except (TypeError, ValueError):
        raise ValueError(f"end_reason: {code!r} is not a number") from None
    if not value.is_integer() or not 0 <= value < len(END_REASONS):
        raise ValueError(
            f"end_reason: {code!r} is not a code (0..{len(END_REASONS) - 1}, see END_REASONS)"
        )
    return END_REASONS[int(value)]["name"]
