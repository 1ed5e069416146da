"""Cross-language behaviour of the Rust core as Python sees it."""

from __future__ import annotations

import numpy as np
import pytest

import tandemlift
from tandemlift import TandemLiftError, _core


def short_run(seed: int, seconds: float = 2.0, scenario: str = "figure8"):
    run = _core.BaselineRun(scenario, seed=seed)
    run.advance(seconds)
    return run


def test_scenario_names_cover_the_paper():
    names = tandemlift.scenario_names()
    for name in ["figure8", "switch", "noise1", "noise2", "noise3", "S", "U"]:
        assert name in names


def test_same_seed_same_trace_bitwise():
    a = short_run(3).trace()
    b = short_run(3).trace()
    assert a.keys() == b.keys()
    for key in a:
        assert a[key].tobytes() == b[key].tobytes(), key


def test_different_seeds_differ():
    a = short_run(1).trace()
    b = short_run(2).trace()
    assert not np.array_equal(a["FF_x_hat"], b["FF_x_hat"])


def test_trace_has_the_papers_signals():
    trace = short_run(0, 1.0).trace()
    for key in [
        "t",
        "ref_x",
        "c2_x",
        "x_e",
        "y_e",
        "theta_e",
        "eta1",
        "eta2",
        "v",
        "v_hat",
        "w",
        "w_d",
        "FL_x_des",
        "FL_x",
        "FF_x",
        "FF_x_hat",
        "trigger",
    ]:
        assert key in trace
        assert trace[key].dtype == np.float64
    assert len(trace["t"]) == 100  # 1 s recorded at the 100 Hz outer rate
    assert np.all(np.diff(trace["t"]) > 0)


def test_metrics_have_the_required_keys():
    m = short_run(0, 1.0).metrics()
    for key in ["x_e", "y_e", "eta1", "eta2", "F_Fx_hat", "F_Fy_hat"]:
        assert key in m["rmse"]
        assert np.isfinite(m["rmse"][key])
    assert m["seed"] == 0 and m["scenario"] == "figure8"


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        ({"scenario": "figure9"}, "unknown scenario `figure9`"),
        ({"scenario": "figure8", "seed": -1}, "seed"),
        ({"scenario": "figure8", "scenario_file": "/nonexistent.toml"}, "nonexistent"),
        ({"scenario": "figure8", "gains": "fast"}, "unknown gain set `fast`"),
    ],
)
def test_bad_arguments_raise_named_errors(kwargs, fragment):
    with pytest.raises(TandemLiftError, match=fragment):
        _core.BaselineRun(**kwargs)


def test_the_papers_gains_fly_a_different_baseline():
    tuned = _core.BaselineRun("figure8", seed=0)
    paper = _core.BaselineRun("figure8", seed=0, gains="paper")
    default = _core.BaselineRun("figure8", seed=0, gains="tuned")
    for run in (tuned, paper, default):
        run.advance(5.0)
    assert tuned.metrics()["rmse"] == default.metrics()["rmse"]
    assert tuned.metrics()["rmse"] != paper.metrics()["rmse"]


@pytest.mark.parametrize("seconds", [float("nan"), float("inf"), -1.0, 0.0])
def test_advance_rejects_bad_durations(seconds):
    run = _core.BaselineRun("figure8")
    with pytest.raises(TandemLiftError, match="seconds"):
        run.advance(seconds)


def test_malformed_scenario_file_names_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[plant]\nmass_of_payload = 3\n")
    with pytest.raises(TandemLiftError, match="mass_of_payload"):
        _core.BaselineRun("figure8", scenario_file=str(bad))


def test_impossible_parameters_name_the_field(tmp_path):
    for body, field in [
        ("[plant.payload]\nmass = -0.5\n", "payload.mass"),
        ("[plant.payload]\ncable_follower = 0.0\n", "payload.cable_follower"),
        ("[plant.leader]\ninertia = [0.0347, 0.0458, 0.0977]\n", "leader.inertia"),
    ]:
        f = tmp_path / "p.toml"
        f.write_text(body)
        with pytest.raises(TandemLiftError, match=field.replace(".", r"\.")):
            _core.BaselineRun("figure8", scenario_file=str(f))


@pytest.mark.parametrize("gains", ["tuned", "paper"])
def test_run_baseline_flies_the_chosen_gain_set(gains):
    trace, metrics = tandemlift.run_baseline("S", seed=1, gains=gains)
    run = _core.BaselineRun("S", seed=1, gains=gains)
    run.advance(1e9)
    assert metrics["rmse"] == run.metrics()["rmse"]
    assert trace["x_e"].tobytes() == run.trace()["x_e"].tobytes()


def test_run_baseline_defaults_to_the_environments_gains():
    import inspect

    default = inspect.signature(tandemlift.run_baseline).parameters["gains"].default
    assert default == next(k["default"] for k in _core.env_keywords() if k["name"] == "gains")
    tuned = tandemlift.run_baseline("S")[1]
    assert tuned["rmse"] != tandemlift.run_baseline("S", gains="paper")[1]["rmse"]
    with pytest.raises(ValueError, match="gains") as e:
        tandemlift.run_baseline("S", gains="fast")
    assert isinstance(e.value, TandemLiftError)


def test_a_bad_duration_is_an_invalid_argument():
    run = _core.BaselineRun("figure8")
    with pytest.raises(_core.InvalidArgumentError, match="invalid argument `seconds`"):
        run.advance(-1.0)
