"""An env keyword out of its range is refused in its own unit and with its own range: rates in
rad/s, accelerations in m/s^2, a fraction at most 1, and an int too large for any (2**64) said
as the keyword's range, not as "not non-negative"."""

from __future__ import annotations

import pytest

from tandemlift.envs import TandemLiftEnv, TeamVectorEnv


@pytest.mark.parametrize(
    ("keyword", "value", "said"),
    [
        ("rate_bound", 1e5, "must be in [0.001, 1000] rad/s, got 100000"),
        ("yaw_rate_bound", 0.0, "must be in [0.001, 1000] rad/s, got 0"),
        ("accel_bound", 2e3, "must be in [0.001, 1000] m/s^2, got 2000"),
        ("level_residual_fraction", 2.0, "must be in [0.001, 1], got 2"),
        ("follower_bound", 2e4, "must be in [0.001, 10000] N, got 20000"),
    ],
)
def test_an_action_range_is_checked_in_its_own_unit(keyword, value, said):
    with pytest.raises(ValueError, match=keyword) as e:
        TandemLiftEnv(role="follower", **{keyword: value})
    assert said in str(e.value)


@pytest.mark.parametrize(
    ("keyword", "value", "said"),
    [
        ("message_size", 2**64, "must be an integer in [0, 16], got 18446744073709551616"),
        ("message_size", 10**40, "must be an integer in [0, 16], got 1" + "0" * 40),
        ("message_size", -(2**70), "must be a non-negative integer"),
        ("action_repeat", 2**64, "must be an integer in [1, 10000], got 18446744073709551616"),
    ],
)
def test_an_int_too_large_for_any_is_said_as_the_keyword_range(keyword, value, said):
    with pytest.raises(ValueError, match=keyword) as e:
        TeamVectorEnv(1, **{keyword: value})
    assert said in str(e.value)
