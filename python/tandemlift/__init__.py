"""TandemLift: communication-free cooperative aerial transport.

The physics (Rapier), the sensors, the disturbances and the paper's baseline run in Rust
(``tandemlift._core``); this package adds the command line, plots and Gymnasium environments.
"""

from __future__ import annotations

import os

from tandemlift import _core
from tandemlift._core import TandemLiftError, scenario_names
from tandemlift._seeds import check_seed

__all__ = [
    "END_REASONS",
    "TandemLiftError",
    "end_reason",
    "scenario_names",
    "run_baseline",
    "_core",
    "envs",
]
__version__ = _core.__version__

# Registers TandemLift/Leader-v0 and TandemLift/Follower-v0 with Gymnasium (see tandemlift.envs).
from tandemlift import envs  # noqa: E402
from tandemlift.envs.endings import END_REASONS, end_reason  # noqa: E402


def run_baseline(
    scenario: str,
    seed: int = 0,
    scenario_file: str | os.PathLike[str] | None = None,
    progress=None,
    gains: str = envs._keywords.DEFAULTS["gains"],
):
    """Run the paper's baseline on a named scenario or a task file; returns ``(trace, metrics)``.
    ``scenario_file`` (a world overlay) is deprecated: a task file with ``extends`` says it.

    ``trace`` maps signal names to numpy arrays (one row per recorded instant), ``metrics`` is
    the dictionary written to ``metrics.json``. ``progress``, if given, is called with the
    simulated time after every simulated second. ``gains`` picks the baseline's gain set (one of
    ``_core.gain_set_names()``: ``"tuned"``, re-tuned for this plant and carried to the payload
    flown by the gain rule, ``"tuned_fixed"``, the same numbers whatever the payload, or
    ``"paper"``, the paper's published numbers), as the environments' keyword of the same name
    does. ``seed`` is a u64 (an int in [0, 2**64)). A run that fails (a crash, a divergence, a
    numerical error) ends early: ``metrics["failure"]`` names why and the trace holds what was
    flown.
    """
    if isinstance(scenario_file, os.PathLike):
        scenario_file = os.fspath(scenario_file)
    envs._keywords.warn_deprecated({"scenario_file": scenario_file}, stacklevel=2)
    seed = None if seed is None else check_seed(seed)
    run = _core.BaselineRun(scenario, seed=seed, scenario_file=scenario_file, gains=gains)
    while not run.done:
        run.advance(1.0)
        if progress is not None:
            progress(run.time, run.duration)
    return run.trace(), run.metrics()
