"""Planning scenarios (paper sec. VII) from Python: `tandemlift run popup` with its map plot, the
world data `BaselineRun.world()` exposes, and the Gymnasium environment on an obstacle map."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np

import tandemlift  # registers the environments
from tandemlift import _core
from tandemlift.cli import main


def test_planning_scenarios_are_listed():
    names = _core.scenario_names()
    assert "obstacles" in names and "popup" in names


def test_run_popup_writes_the_map_and_reaches_the_goal(tmp_path, capsys):
    out = tmp_path / "popup"
    assert main(["run", "popup", "--out", str(out), "--seed", "0"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["failure"] is None
    assert metrics["goal_reached"] is True
    assert metrics["replans"] == 1
    assert metrics["min_clearance"] > 0.0
    assert (out / "map.png").stat().st_size > 10_000
    assert (out / "trajectory.png").exists()
    assert "goal reached: yes" in capsys.readouterr().out


def test_other_scenarios_have_no_world_and_no_planning_metrics():
    run = _core.BaselineRun("S", seed=0)
    run.advance(0.5)
    assert run.world() is None
    assert "goal_reached" not in run.metrics()


def test_world_exposes_grid_plans_and_popups():
    run = _core.BaselineRun("popup", seed=1)
    world = run.world()
    grid = world["occupancy"]
    assert grid.dtype == np.uint8 and grid.ndim == 2
    res = world["resolution"]
    x0, x1, y0, y1 = world["extent"]
    assert (x1 - x0, y1 - y0) == (grid.shape[1] * res, grid.shape[0] * res)
    # Row 0 is the lowest y: the cell under the middle block (x 11-15, y 7-13) is occupied, the
    # start is free, and the popup is not in the true world before it appears.
    cell = lambda x, y: grid[int((y - y0) / res), int((x - x0) / res)]  # noqa: E731
    assert cell(13.0, 10.0) == 1 and cell(*world["start"][:2]) == 0
    popup = world["popups"][0]
    centre = [(a + b) / 2 for a, b in zip(popup["min"], popup["max"], strict=True)]
    assert cell(*centre) == 0 and popup["detected"] is None
    assert len(world["plans"]) == 1
    run.advance(run.duration + 30.0)
    world = run.world()
    grid = world["occupancy"]
    assert cell(*centre) == 1
    assert popup["time"] <= world["popups"][0]["detected"]
    first, second = world["plans"]
    assert first["path"].shape[1] == 3 and first["reference"].shape[1] == 3
    assert first["waypoints"].shape[1] == 2
    assert second["t"] == world["popups"][0]["detected"]
    np.testing.assert_allclose(second["reference"][0, 1:], second["start"][:2], atol=1e-9)
    np.testing.assert_allclose(second["reference"][-1, 1:], world["goal"][:2], atol=1e-6)


def test_gym_env_on_obstacles_runs_and_terminates_on_collision():
    env = gym.make("TandemLift/Leader-v0", scenario="obstacles")
    obs, info = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape
    for _ in range(20):
        obs, reward, terminated, truncated, info = env.step(info["baseline_action"])
        assert np.isfinite(obs).all() and np.isfinite(reward)
        assert not (terminated or truncated)
    # Full backward force drags the system off the map's west edge behind the start: the
    # episode terminates with the closed loop's collision reason.
    env.reset(seed=0)
    for _ in range(500):
        obs, reward, terminated, truncated, info = env.step(np.array([-1.0, 0.0], np.float32))
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert tandemlift.end_reason(info["end_reason"]) == "collision", info["end_reason"]
    message = env.unwrapped.end_message
    assert message.startswith("collision: "), message
    env.close()


def test_the_obstacle_sensor_is_set_from_the_world_file(tmp_path, capsys):
    """``[sensors.obstacles]`` reaches the leader's sensor: with a range of a millimetre it never
    sees the popup in time, does not replan and hits it; a bad value names its key and line."""
    blind = tmp_path / "blind.toml"
    blind.write_text('extends = "popup"\n[sensors.obstacles]\nrange = 0.001\n')
    assert main(["run", str(blind), "--out", str(tmp_path / "b"), "--no-plots"]) == 1
    metrics = json.loads((tmp_path / "b" / "metrics.json").read_text())
    assert metrics["replans"] == 0 and metrics["failure"].startswith("collision")
    capsys.readouterr()
    blind.write_text('extends = "popup"\n[sensors.obstacles]\nnoise_std = 1e6\n')
    assert main(["run", str(blind), "--out", str(tmp_path / "c"), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert "sensors.obstacles.noise_std" in err and "line 3 of" in err, err
