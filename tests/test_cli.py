"""The `tandemlift` command line, end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tandemlift.cli import main

REQUIRED = ["x_e", "y_e", "eta1", "eta2", "F_Fx_hat", "F_Fy_hat"]


def test_run_writes_trace_metrics_and_plots(tmp_path, capsys):
    out = tmp_path / "S"
    assert main(["run", "S", "--out", str(out), "--seed", "1"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    for key in REQUIRED:
        assert key in metrics["rmse"]
    header = (out / "trace.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t" and "x_e" in header and "trigger" in header
    for png in ["trajectory", "tracking_errors", "eta", "follower_force", "trigger"]:
        assert (out / f"{png}.png").stat().st_size > 1000
    printed = capsys.readouterr().out
    assert "| x_e |" in printed and "paper" in printed


def test_run_flies_the_chosen_gain_set(tmp_path):
    out = tmp_path / "paper"
    assert main(["run", "S", "--out", str(out), "--gains", "paper", "--no-plots"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["gains"] == "paper"
    tuned = tmp_path / "tuned"
    assert main(["run", "S", "--out", str(tuned), "--no-plots"]) == 0
    assert json.loads((tuned / "metrics.json").read_text())["gains"] == "tuned"
    assert metrics["rmse"] != json.loads((tuned / "metrics.json").read_text())["rmse"]


def test_unknown_scenario_is_a_clear_error(tmp_path, capsys):
    assert main(["run", "figure9", "--out", str(tmp_path)]) == 2
    assert "unknown scenario `figure9`" in capsys.readouterr().err


def test_console_script_is_installed():
    exe = Path(sys.executable).with_name("tandemlift")
    if not exe.exists():
        pytest.skip("console script not on this interpreter's bin path")
    res = subprocess.run([str(exe), "list"], capture_output=True, text=True, check=True)
    assert "figure8" in res.stdout.split()
