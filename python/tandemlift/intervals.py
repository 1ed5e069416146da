"""The 95 % confidence interval of a mean, the one every evaluation table prints.

:func:`mean_ci95` gives a list of per-seed values' mean, sample standard deviation and the
half-width of the mean's interval from Student's t (``scipy.stats.t``); the interval of a paired
comparison (:func:`paired_ci95`) is the same interval over the per-seed differences.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def t_quantile_975(dof: int) -> float:
    """0.975 quantile of Student's t with ``dof`` degrees of freedom (``scipy.stats.t``), the
    factor of a 95 % confidence half-width; NaN below one degree of freedom."""
    if dof <= 0:
        return float("nan")
    # Imported here: scipy.stats takes about a second to import, and only the tables need it.
    from scipy import stats

    return float(stats.t.ppf(0.975, dof))


def mean_ci95(values: Sequence[float]) -> tuple[float, float, float]:
    """Mean, sample standard deviation and the half-width of the mean's 95 % interval
    (Student's t with ``n - 1`` degrees of freedom). One value has no measured spread: its
    standard deviation and half-width are 0; no values give NaN for all three."""
    v = np.asarray(values, dtype=float)
    n = len(v)
    if n == 0:
        return math.nan, math.nan, math.nan
    if n == 1:
        return float(v[0]), 0.0, 0.0
    std = float(v.std(ddof=1))
    return float(v.mean()), std, t_quantile_975(n - 1) * std / math.sqrt(n)


def paired_ci95(a: Sequence[float], b: Sequence[float]) -> tuple[float, float]:
    """Mean and 95 % half-width (:func:`mean_ci95`) of the differences ``a[i] - b[i]`` of two
    lists of one seed per place."""
    if len(a) != len(b):
        raise ValueError(f"paired values need one of each per seed: {len(a)} and {len(b)}")
    mean, _, half = mean_ci95(np.asarray(a, float) - np.asarray(b, float))
    return mean, half
