"""A long team episode with the widest learned channel and a link at every period keeps its
resident memory flat: the env keeps no link log (only a run that records its trace does)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tandemlift.envs import TeamVectorEnv

STATUS = Path("/proc/self/status")
# The widest learned channel (the core's `MAX_MESSAGE_SIZE`).
WIDEST = 16


def resident_mb() -> float:
    """This process's resident set [MB]."""
    for line in STATUS.read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS in /proc/self/status")


@pytest.mark.skipif(not STATUS.exists(), reason="reads /proc/self/status")
def test_a_long_channel_episode_keeps_memory_flat(tmp_path):
    task = tmp_path / "figure8_long_link.toml"
    # figure8 and 300 s of hold after it (41,200 outer periods) over a link at every period.
    task.write_text(
        'extends = "figure8"\n\n[link]\nenabled = true\nrate_hz = 100.0\nlatency = 0.02\n\n'
        "[task.episode]\nhold = 300.0\n"
    )
    k = WIDEST
    env = TeamVectorEnv(1, scenario=str(task), message_size=k, action_repeat=1)
    env.reset(seed=0)

    def fly(steps: int, start: int) -> None:
        for s in range(start, start + steps):
            message = np.sin(0.01 * (s + np.arange(k, dtype=np.float32)))
            action = np.concatenate([np.zeros(2, np.float32), message.astype(np.float32)])
            _, _, terminated, truncated, _ = env.step(
                {"leader": action[None], "follower": action[None]}
            )
            assert not (np.any(terminated) or np.any(truncated)), s

    fly(2_000, 0)
    before = resident_mb()
    # 38,000 periods: with a log of every message (two a period, each with its 16 numbers) the
    # env grew by about 17 MB over them.
    fly(38_000, 2_000)
    grown = resident_mb() - before
    assert grown < 5.0, f"resident memory grew by {grown:.1f} MB over 38,000 steps"
    assert env.link(0)["sent_period"].size == 0
