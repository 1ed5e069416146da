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


def test_evaluate_gains_choices_and_default():
    from tandemlift import _core
    from tandemlift.cli import build_parser

    argv = ["evaluate", "--role", "leader", "--policy", "baseline", "--out", "x"]
    args = build_parser().parse_args(argv)
    default = next(k["default"] for k in _core.env_keywords() if k["name"] == "gains")
    assert args.gains == default == "tuned"
    for gains in _core.gain_set_names():
        assert build_parser().parse_args([*argv, "--gains", gains]).gains == gains
    with pytest.raises(SystemExit):
        build_parser().parse_args([*argv, "--gains", "fast"])


def read_csv(path: Path) -> list[dict[str, str]]:
    import csv

    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("gains", ["tuned", "paper"])
def test_evaluate_flies_and_records_the_chosen_gain_set(tmp_path, gains):
    from tandemlift import _core

    out = tmp_path / gains
    argv = ["evaluate", "--role", "follower", "--policy", "baseline", "--scenarios", "S"]
    argv += ["--seeds", "1", "--out", str(out), "--quiet", "--gains", gains]
    assert main(argv) == 0
    (episode,) = read_csv(out / "episodes.csv")
    assert episode["gains"] == gains
    (row,) = read_csv(out / "summary.csv")
    assert row["gains"] == gains
    assert f"`{gains}`" in (out / "summary.md").read_text()
    direct = _core.BaselineRun("S", seed=0, gains=gains)
    direct.advance(1e9)
    assert float(episode["x_e"]) == pytest.approx(direct.metrics()["rmse"]["x_e"], abs=1e-6)


def test_evaluate_refuses_a_bad_scenario_before_running_any_episode(tmp_path, capsys):
    out = tmp_path / "eval"
    argv = ["evaluate", "--role", "leader", "--policy", "baseline", "--scenarios", "S,figure9"]
    assert main([*argv, "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert "unknown scenario `figure9`" in captured.err
    assert "seed" not in captured.err  # no episode ran (none was reported)
    assert not (out / "episodes.csv").exists()


def test_info_prints_the_spec_and_refuses_bad_settings(capsys):
    from tandemlift import cli

    assert cli.main(["info", "follower", "--set", "action_level=ctbr", "--json"]) == 0
    spec = json.loads(capsys.readouterr().out)
    (follower,) = spec["agents"]
    assert follower["action_level"] == "ctbr" and len(follower["action"]) == 4
    assert cli.main(["info", "team", "--set", "message_size=99"]) == 2
    assert "message_size" in capsys.readouterr().err
    assert cli.main(["info", "team", "--set", "no_such=1"]) == 2
    assert "no_such" in capsys.readouterr().err
