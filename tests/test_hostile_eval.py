"""Hostile input on the evaluation surfaces: policy folders whose ``training.json`` or
``normalization.json`` holds the wrong types, huge or non-finite numbers or deep nesting, and
lineups whose channels do not match. Each is a one-line error before the first episode, from the
Python API (``ValueError``) and from ``tandemlift evaluate`` (exit 2, nothing written), never a
traceback; and an env built from a relative task path unpickles from any working directory."""

from __future__ import annotations

import json
import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from tandemlift import evaluate as ev
from tandemlift import intervals, pairing
from tandemlift import policy_files as pf
from tandemlift.cli import main
from tandemlift.seats import Lineup, Seat, load_pair, load_seat

ROOT = Path(__file__).resolve().parents[1]
POLICIES = ROOT / "train/policies"
CHANNEL = POLICIES / "team_channel"
SILENT = POLICIES / "team_silent_link"
LINK_TASK = ROOT / "train/configs/team/tasks/noise2_link.toml"
FILES = [pf.TRAINING_FILE, pf.WEIGHTS_FILE, pf.NORMALIZATION_FILE]


def cli(capsys, *argv: str) -> tuple[int, list[str]]:
    code = main(list(argv))
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err.strip().splitlines()


def refused_by_cli(capsys, out: Path, *argv: str) -> str:
    """``tandemlift evaluate ARGV --out OUT`` exits 2 with one line and writes nothing."""
    code, lines = cli(capsys, "evaluate", *argv, "--seeds", "1", "--out", str(out), "--quiet")
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith("tandemlift: error: "), lines
    assert not out.exists() or not any(out.iterdir())
    return lines[0]


# --- channels ------------------------------------------------------------------------------------


@pytest.mark.parametrize("role", ["leader", "follower"])
def test_a_channel_actor_cannot_fly_alone(role, tmp_path, capsys):
    policy = pf.load_trained(CHANNEL / role, role)
    with pytest.raises(ValueError, match=r"learned message channel \(message_size=2\)") as e:
        ev.evaluate(role, [policy], ["noise2"], [0])
    assert "\n" not in str(e.value) and "--team" in str(e.value)
    with pytest.raises(ValueError, match="partner"):
        Lineup.single(load_seat(CHANNEL / role, role))
    line = refused_by_cli(capsys, tmp_path / "out", "--role", role, "--policy", str(CHANNEL / role))
    assert "message_size=2" in line and "single-agent env" in line


@pytest.mark.parametrize(
    "leader, follower",
    [
        (CHANNEL / "leader", SILENT / "follower"),
        (SILENT / "leader", CHANNEL / "follower"),
        (CHANNEL / "leader", "baseline"),
        ("baseline", CHANNEL / "follower"),
    ],
    ids=["channel+silent", "silent+channel", "channel+baseline", "baseline+channel"],
)
def test_a_team_of_two_channels_is_refused_before_the_first_episode(
    leader, follower, tmp_path, capsys
):
    with pytest.raises(ValueError, match="a team shares one channel") as e:
        load_pair(leader=leader, follower=follower)
    assert "\n" not in str(e.value)
    leaders = pairing.load_players([str(leader)], "leader")
    followers = pairing.load_players([str(follower)], "follower")
    with pytest.raises(ValueError, match="message_size=2"):
        pairing.check_settings(leaders, followers, [str(LINK_TASK)], ev.DEFAULT_GAINS)
    line = refused_by_cli(
        capsys,
        tmp_path / "out",
        "--team",
        "--leader",
        str(leader),
        "--follower",
        str(follower),
        "--scenarios",
        str(LINK_TASK),
    )
    assert "a team shares one channel" in line


def test_one_channel_leader_among_silent_ones_refuses_the_whole_grid(tmp_path, capsys):
    line = refused_by_cli(
        capsys,
        tmp_path / "out",
        "--team",
        "--leader",
        str(SILENT / "leader"),
        "--leader",
        str(CHANNEL / "leader"),
        "--follower",
        str(SILENT / "follower"),
        "--scenarios",
        str(LINK_TASK),
    )
    assert "message_size=2" in line


def test_a_channel_team_without_a_link_is_refused(tmp_path, capsys):
    with pytest.raises(ValueError, match="link"):
        load_pair(CHANNEL).make_env(1, "noise2", ev.DEFAULT_GAINS)
    line = refused_by_cli(
        capsys,
        tmp_path / "out",
        "--team",
        "--leader",
        str(CHANNEL / "leader"),
        "--follower",
        str(CHANNEL / "follower"),
        "--scenarios",
        "noise2",
    )
    assert "link" in line


def test_channel_and_silent_teams_pass_the_check_from_any_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for team in (CHANNEL, SILENT, POLICIES / "team"):
        pair = load_pair(team)
        assert pair.seats[0].message_size == pair.seats[1].message_size
        pair.make_env(1, str(LINK_TASK), ev.DEFAULT_GAINS).close()
    assert Seat("leader").message_size == 0


# --- policy folders ------------------------------------------------------------------------------


def copy_policy(dst: Path, src: Path = POLICIES / "leader") -> Path:
    dst.mkdir(parents=True)
    for f in FILES:
        shutil.copy(src / f, dst / f)
    return dst


def nested(depth: int) -> object:
    value: object = 1
    for _ in range(depth):
        value = [value]
    return value


def _set(path: str, value: object):
    def edit(record: dict) -> dict:
        *parents, key = path.split(".")
        target = record
        for p in parents:
            target = target[p]
        target[key] = value
        return record

    return edit


# Every field the loader reads, given a wrong type, a huge or a non-finite number.
TRAINING = {
    "activation_list": (_set("config.ppo.activation_fn", ["tanh"]), r"activation_fn \['tanh'\]"),
    "activation_dict": (_set("config.ppo.activation_fn", {"a": 1}), "activation_fn"),
    "activation_number": (_set("config.ppo.activation_fn", 3), "activation_fn 3 is not"),
    "activation_null": (_set("config.ppo.activation_fn", None), "activation_fn None is not"),
    "env_id_list": (_set("config.env.id", ["TandemLift/Leader-v0"]), "config.env.id"),
    "env_id_dict": (_set("config.env.id", {}), "config.env.id"),
    "env_id_number": (_set("config.env.id", 7), "config.env.id 7 is not"),
    "env_not_object": (_set("config.env", [1, 2]), r"no 'config\.env\.id'"),
    "ppo_not_object": (_set("config.ppo", "MlpPolicy"), r"no 'config\.ppo\.policy'"),
    "config_list": (_set("config", []), r"no 'config\.env'"),
    "record_list": (lambda d: [d], r"no 'config\.env'"),
    "policy_list": (_set("config.ppo.policy", ["MlpPolicy"]), "is not supported"),
    "net_arch_str": (_set("config.ppo.net_arch", "64,64"), "net_arch must be a list"),
    "net_arch_floats": (_set("config.ppo.net_arch", [64.0, 64]), "net_arch must be a list"),
    "net_arch_bools": (_set("config.ppo.net_arch", [True]), "net_arch must be a list"),
    "net_arch_huge": (_set("config.ppo.net_arch", [10**300]), "more than 4096"),
    "net_arch_long": (_set("config.ppo.net_arch", [1] * 100), "more than 16"),
    "log_std_huge_int": (_set("config.ppo.log_std_init", 10**400), "log_std_init must be"),
    "log_std_str": (_set("config.ppo.log_std_init", "-1"), "log_std_init must be"),
    "log_std_bool": (_set("config.ppo.log_std_init", True), "log_std_init must be"),
    "log_std_list": (_set("config.ppo.log_std_init", [-1.0]), "log_std_init must be"),
    "message_size_huge": (_set("config.env.message_size", 2**64), r"in \[0, 16\]: 1844"),
    "message_size_negative": (_set("config.env.message_size", -1), r"in \[0, 16\]"),
    "message_size_float": (_set("config.env.message_size", 2.0), r"in \[0, 16\]"),
    "message_size_list": (_set("config.env.message_size", [2]), r"in \[0, 16\]"),
    "action_mode_list": (_set("config.env.action_mode", ["residual"]), "env settings"),
    "action_mode_number": (_set("config.env.action_mode", 1), "env settings"),
    "action_level_dict": (_set("config.env.action_level", {"x": 1}), "env settings"),
    "action_repeat_huge": (_set("config.env.action_repeat", 10**30), "env settings"),
    "action_repeat_str": (_set("config.env.action_repeat", "5"), "env settings"),
    "action_repeat_zero": (_set("config.env.action_repeat", 0), "env settings"),
    "privileged_str": (_set("config.env.privileged", "yes"), "env settings"),
    "fraction_huge": (
        lambda d: _set("config.env.action_level", "acceleration")(
            _set("config.env.level_residual_fraction", 1e300)(d)
        ),
        "env settings",
    ),
    "fraction_nested": (
        lambda d: _set("config.env.action_level", "acceleration")(
            _set("config.env.level_residual_fraction", nested(20))(d)
        ),
        "env settings",
    ),
    "deep_unread_field": (_set("notes", nested(100)), "nested more than 32 deep"),
}


def write_record(folder: Path, edit) -> None:
    file = folder / pf.TRAINING_FILE
    out = edit(json.loads(file.read_text()))
    file.write_text(json.dumps(out))


def refused_folder(folder: Path, file: str, match: str, tmp_path: Path, capsys) -> None:
    with pytest.raises(pf.PolicyLoadError, match=match) as e:
        pf.load_trained(folder, "leader")
    assert str(folder / file) in str(e.value) and "\n" not in str(e.value)
    line = refused_by_cli(capsys, tmp_path / "out", "--role", "leader", "--policy", str(folder))
    assert str(folder / file) in line


@pytest.mark.parametrize("case", list(TRAINING))
def test_a_hostile_training_json_is_one_line(case, tmp_path, capsys):
    folder = copy_policy(tmp_path / "leader")
    edit, match = TRAINING[case]
    write_record(folder, edit)
    refused_folder(folder, pf.TRAINING_FILE, match, tmp_path, capsys)


RAW_TRAINING = {
    "deep_50000": ("[" * 50_000 + "]" * 50_000, "nested more than 32 deep"),
    "deep_object": ('{"a":' * 5000 + "1" + "}" * 5000, "nested more than 32 deep"),
    "deep_33": ("[" * 33 + "]" * 33, "nested more than 32 deep"),
    "nan": ('{"config": {"env": NaN}}', "NaN is not a number JSON allows"),
    "infinity": ('{"config": {"env": -Infinity}}', "Infinity is not a number JSON allows"),
    "overflow_float": ('{"config": {"ppo": {"log_std_init": 1e999}}}', "beyond the largest"),
    "digits_5000": ('{"x": ' + "9" * 5000 + "}", "not valid JSON"),
    "not_utf8": (b'{"x": "\xff"}', "cannot read it"),
}


@pytest.mark.parametrize("case", list(RAW_TRAINING))
def test_a_malformed_training_json_text_is_one_line(case, tmp_path, capsys):
    folder = copy_policy(tmp_path / "leader")
    text, match = RAW_TRAINING[case]
    file = folder / pf.TRAINING_FILE
    file.write_bytes(text if isinstance(text, bytes) else text.encode())
    refused_folder(folder, pf.TRAINING_FILE, match, tmp_path, capsys)


def test_a_json_file_beyond_the_size_bound_is_not_read_whole(tmp_path, capsys, monkeypatch):
    folder = copy_policy(tmp_path / "leader")
    monkeypatch.setattr(pf, "MAX_JSON_BYTES", 4096)
    refused_folder(folder, pf.TRAINING_FILE, "larger than 4096 bytes", tmp_path, capsys)


def _norm(path: str, value: object):
    def edit(data: dict) -> dict:
        return _set(path, value)(data)

    return edit


NORMALIZATION = {
    "count_huge_int": (_norm("obs_rms.count", 10**400), "count must be a non-negative"),
    "mean_huge_int": (
        lambda d: (d["obs_rms"]["mean"].__setitem__(0, 10**400), d)[1],
        "obs_rms.mean must be a list",
    ),
    "clip_huge_int": (_norm("clip_obs", 10**400), "clip_obs must be a positive number"),
    "epsilon_list": (_norm("epsilon", [1e-8]), "epsilon must be a positive number"),
    "gamma_str": (_norm("gamma", "0.99"), "gamma must be a number"),
    "format_list": (_norm("format", [1]), r"format \[1\] is not 1"),
    "obs_rms_list": (_norm("obs_rms", [0.0]), "obs_rms must have the keys"),
    "ret_rms_mean_list": (_norm("ret_rms.mean", [0.0]), r"ret_rms\.mean must be a number"),
    "deep_mean": (_norm("obs_rms.mean", nested(40)), "nested more than 32 deep"),
}


@pytest.mark.parametrize("case", list(NORMALIZATION))
def test_a_hostile_normalization_json_is_one_line(case, tmp_path, capsys):
    folder = copy_policy(tmp_path / "leader")
    edit, match = NORMALIZATION[case]
    file = folder / pf.NORMALIZATION_FILE
    file.write_text(json.dumps(edit(json.loads(file.read_text()))))
    refused_folder(folder, pf.NORMALIZATION_FILE, match, tmp_path, capsys)


def test_a_silent_record_with_message_size_zero_flies_alone(tmp_path):
    folder = copy_policy(tmp_path / "leader")
    write_record(folder, _set("config.env.message_size", 0))
    policy = pf.load_trained(folder, "leader")
    env = Lineup.single(Seat("leader", "x", policy)).make_env(1, "noise1", ev.DEFAULT_GAINS)
    env.close()


def test_the_shipped_json_files_are_within_the_bounds():
    files = [f for f in POLICIES.glob("**/*.json") if f.parent.name != "evaluation"]
    assert files, POLICIES
    for file in files:
        assert file.stat().st_size <= pf.MAX_JSON_BYTES, file
        assert pf._depth(json.loads(file.read_text())) <= pf.MAX_JSON_DEPTH, file


# --- pickling ------------------------------------------------------------------------------------


def test_an_env_of_a_relative_task_path_unpickles_from_another_directory(tmp_path, monkeypatch):
    import gymnasium as gym

    from tandemlift.envs import TeamVectorEnv

    monkeypatch.chdir(ROOT)
    relative = str(LINK_TASK.relative_to(ROOT))
    envs = [
        TeamVectorEnv(1, scenario=relative, message_size=2),
        gym.make("TandemLift/Leader-v0", scenario=relative).unwrapped,
    ]
    blobs = [pickle.dumps(env) for env in envs]
    for env in envs:
        env.close()
    monkeypatch.chdir(tmp_path)
    for blob in blobs:
        copy = pickle.loads(blob)
        assert copy._arguments["scenario"] == str(LINK_TASK)
        copy.reset(seed=0)
        copy.close()


def test_a_named_scenario_is_recorded_as_given(tmp_path, monkeypatch):
    import gymnasium as gym

    monkeypatch.chdir(tmp_path)
    env = gym.make("TandemLift/Leader-v0", scenario="noise1").unwrapped
    assert env._arguments["scenario"] == "noise1"
    env.close()


# --- the one interval -----------------------------------------------------------------------------


def test_the_interval_of_no_one_and_many_values():
    assert all(np.isnan(intervals.mean_ci95([])))
    assert intervals.mean_ci95([0.3]) == (0.3, 0.0, 0.0)
    mean, sd, half = intervals.mean_ci95([1.0, 2.0, 3.0])
    assert (mean, sd) == (2.0, 1.0)
    assert half == pytest.approx(intervals.t_quantile_975(2) / np.sqrt(3))
    assert intervals.paired_ci95([2.0, 3.0, 5.0], [1.0, 1.0, 1.0]) == pytest.approx(
        (7 / 3, intervals.mean_ci95([1.0, 2.0, 4.0])[2])
    )
    with pytest.raises(ValueError, match="one of each per seed"):
        intervals.paired_ci95([1.0], [1.0, 2.0])
