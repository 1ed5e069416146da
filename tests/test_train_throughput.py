"""benchmarks/train_throughput.py runs end to end at its smallest settings (one round, one
update per trainer) and prints a rate and a ratio per config; the benchmark itself is not a
test."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("skrl")

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.timeout(120)


def test_smallest_run_prints_both_configs(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "python")}
    done = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks/train_throughput.py"), "--rounds", "1"]
        + ["--steps", "256"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=110,
    )
    assert done.returncode == 0, done.stderr
    for name in ("ppo", "team"):
        line = re.search(
            rf"^  {name} *: env-only +(\d+) +trained +(\d+) +ratio ([\d.]+)$", done.stdout, re.M
        )
        assert line, done.stdout
        assert float(line[1]) > 0 and float(line[2]) > 0 and float(line[3]) > 0
    assert list(tmp_path.iterdir()) == []  # nothing left in the working folder (runs/, ...)
