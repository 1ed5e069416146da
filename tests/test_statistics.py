"""The confidence intervals of the evaluation tables: Student's t from scipy.stats, giving the
printed figures of the tables made before it with a hand-written quantile table."""

from __future__ import annotations

import math
from pathlib import Path

from tandemlift import evaluate as ev
from tandemlift import intervals
from tandemlift.episodes import read_episodes

ROOT = Path(__file__).resolve().parents[1]

# The 0.975 quantiles of Student's t for 1..30 degrees of freedom as printed in standard tables
# (three decimals), the numbers the evaluation used before scipy.
PRINTED_T975 = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
    2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
]  # fmt: skip


def test_the_quantile_rounds_to_the_printed_table():
    for dof, printed in enumerate(PRINTED_T975, start=1):
        assert round(intervals.t_quantile_975(dof), 3) == printed, dof
    assert round(intervals.t_quantile_975(100), 3) == 1.984
    assert math.isnan(intervals.t_quantile_975(0))


def test_a_stored_table_is_reproduced_to_its_printed_precision():
    # The team evaluation's summary was written with the hand-written table; summarising its
    # 360 episodes again with scipy's quantile prints every figure the same.
    folder = ROOT / "train" / "policies" / "team" / "evaluation"
    episodes = read_episodes(folder / "episodes.csv")
    assert len(episodes) == 360
    assert ev.markdown(ev.summarise(episodes)) == (folder / "summary.md").read_text()
