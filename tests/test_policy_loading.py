"""Loading policy folders (:mod:`tandemlift.policy_files`): the data-only format gives the very
actions of SB3's pickled files, runs no pickle, and a corrupt or crafted folder is a one-line
error naming the file (exit code 2 from the CLI), never code run or a traceback."""

from __future__ import annotations

import json
import pickle
import shutil
import subprocess
import sys
import typing
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from tandemlift import policy_files as pf
from tandemlift.cli import main
from tandemlift.episodes import run_episodes
from tandemlift.policy_forward import deterministic_predict
from tandemlift.roles import ENV_IDS
from tandemlift.seats import Lineup, seat_of

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "train/policies"
ROLES = ["leader", "follower"]
NEW_FILES = [pf.TRAINING_FILE, pf.WEIGHTS_FILE, pf.NORMALIZATION_FILE]
OLD_FILES = [pf.TRAINING_FILE, *pf.SB3_FILES]


class _Payload:
    """Unpickling this runs ``code`` (as a crafted file would)."""

    def __init__(self, code: str):
        self.code = code

    def __reduce__(self):
        return (exec, (self.code,))


def crafted_pickle(marker: Path) -> bytes:
    """A pickle that creates ``marker`` when unpickled."""
    return pickle.dumps(_Payload(f"open({str(marker)!r}, 'w').close()"))


def copy_folder(dst: Path, role: str, files: list[str]) -> Path:
    dst.mkdir(parents=True)
    for f in files:
        shutil.copy(SHIPPED / role / f, dst / f)
    return dst


def observations(policy: pf.Policy, role: str, n: int, seed: int = 0) -> np.ndarray:
    """``n`` observations: a closed-loop flight of ``policy`` on noise1, and as many drawn
    around the normalisation statistics with 1, 3 and 30 times their spread."""
    env = gym.make(ENV_IDS[role], **{**policy.env_kwargs, "scenario": "noise1"})
    act = policy.make_act(env)
    out = []
    obs, _ = env.reset(seed=seed)
    while len(out) < n // 2:
        out.append(np.asarray(obs, np.float32))
        obs, _, terminated, truncated, _ = env.step(act(obs))
        if terminated or truncated:
            obs, _ = env.reset(seed=seed + len(out))
    env.close()
    stats = json.loads((SHIPPED / role / pf.NORMALIZATION_FILE).read_text())["obs_rms"]
    rng = np.random.default_rng(seed)
    spread = np.resize([1.0, 3.0, 30.0], n - len(out))[:, None] * np.sqrt(stats["var"])
    far = stats["mean"] + spread * rng.normal(size=(n - len(out), len(stats["mean"])))
    return np.concatenate([np.asarray(out), far.astype(np.float32)])


def actions(policy: pf.Policy, obs: np.ndarray) -> np.ndarray:
    act = policy.make_act(None)
    return np.stack([act(x) for x in obs])


def cli_error(capsys, folder: Path, tmp_path: Path, *extra: str) -> str:
    """Runs ``tandemlift evaluate`` on ``folder``; requires exit code 2 and a one-line message
    on stderr, which it returns."""
    role = "leader"
    code = main(
        ["evaluate", "--role", role, "--policy", str(folder), "--seeds", "1"]
        + ["--scenarios", "noise1", "--out", str(tmp_path / "out"), "--quiet", *extra]
    )
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tandemlift: error: policy"), err
    assert "Traceback" not in err
    return lines[0]


# --- the pickle-free loader gives the pickled loader's actions -----------------------------------


@pytest.mark.parametrize("role", ROLES)
def test_new_loader_acts_bit_for_bit_as_the_pickled_one(role):
    new = pf.load_trained(SHIPPED / role, role)
    old = pf.load_pickled(SHIPPED / role, role)
    assert new.name == old.name == role and new.env_kwargs == old.env_kwargs
    obs = observations(old, role, 400)
    a_new, a_old = actions(new, obs), actions(old, obs)
    assert a_new.dtype == a_old.dtype == np.float32 and a_new.shape == (400, 2)
    assert a_new.tobytes() == a_old.tobytes()
    # both clippings were exercised: saturated actions, normalised observations beyond clip_obs
    assert (np.abs(a_old) == 1.0).any() and (np.abs(a_old) < 1.0).any()
    with open(SHIPPED / role / "vecnormalize.pkl", "rb") as f:  # our own shipped file
        vecnorm = pickle.load(f)
    z = (obs - vecnorm.obs_rms.mean) / np.sqrt(vecnorm.obs_rms.var + vecnorm.epsilon)
    assert (np.abs(z) > vecnorm.clip_obs).any()


@pytest.mark.parametrize(
    "folder, role",
    [("leader", "leader"), ("follower", "follower"), ("follower_ctbr", "follower")]
    + [("team/leader", "leader"), ("team/follower", "follower")],
)
def test_the_predict_shortcut_gives_sb3_predicts_bits(folder, role):
    """``policy_forward.deterministic_predict`` (what both loaders act through) against SB3's own
    ``predict`` on the same network: every shipped policy, row by row and stacked, on flown and
    far-off normalised observations (saturated actions included)."""
    network, _ = pf.network_from_training(SHIPPED / folder, role)
    pf._load_weights(SHIPPED / folder / pf.WEIGHTS_FILE, network)
    fast = deterministic_predict(network)
    rng = np.random.default_rng(0)
    n = network.observation_space.shape[0]
    spread = np.resize([0.3, 1.0, 5.0, 30.0], (200, 1))
    obs = (rng.normal(size=(200, n)) * spread).astype(np.float32)
    want = np.stack([network.predict(x, deterministic=True)[0] for x in obs])
    got = np.stack([fast(x, deterministic=True)[0] for x in obs])
    assert got.dtype == want.dtype == np.float32 and got.shape == want.shape
    assert got.tobytes() == want.tobytes()
    with torch.no_grad():  # pushed past the action bounds, so that the clipping is compared too
        network.action_net.bias += 0.8
    over = np.stack([network.predict(x, deterministic=True)[0] for x in obs[:50]])
    assert (over == 1.0).any() and (over < 1.0).any()
    assert over.tobytes() == np.stack([fast(x, deterministic=True)[0] for x in obs[:50]]).tobytes()
    stacked = fast(obs[:7], deterministic=True)[0]
    assert stacked.tobytes() == network.predict(obs[:7], deterministic=True)[0].tobytes()
    # a stochastic call is SB3's own (the same generator state gives the same draw)
    torch.manual_seed(1)
    drawn = fast(obs[0], deterministic=False)[0]
    torch.manual_seed(1)
    assert drawn.tobytes() == network.predict(obs[0], deterministic=False)[0].tobytes()
    assert drawn.tobytes() != want[0].tobytes()


@pytest.mark.parametrize("role", ROLES)
def test_normalization_json_holds_the_pickled_statistics_exactly(role):
    with open(SHIPPED / role / "vecnormalize.pkl", "rb") as f:
        vecnorm = pickle.load(f)
    data = json.loads((SHIPPED / role / pf.NORMALIZATION_FILE).read_text())
    for key in ["mean", "var"]:
        stored = np.asarray(data["obs_rms"][key], np.float64)
        assert stored.tobytes() == np.asarray(getattr(vecnorm.obs_rms, key)).tobytes(), key
    assert data["ret_rms"]["var"] == float(vecnorm.ret_rms.var)
    for key in ["norm_obs", "norm_reward", "clip_obs", "clip_reward", "gamma", "epsilon"]:
        assert data[key] == getattr(vecnorm, key), key
    assert data == pf.normalization_record(vecnorm, len(data["obs_rms"]["mean"]))


@pytest.mark.parametrize("role", ROLES)
def test_weights_file_holds_the_model_zip_parameters(role):
    from stable_baselines3 import PPO

    state = torch.load(SHIPPED / role / pf.WEIGHTS_FILE, weights_only=True)
    model = PPO.load(SHIPPED / role / "model.zip", device="cpu")  # our own shipped file
    reference = model.policy.state_dict()
    assert list(state) == list(reference)
    for k, v in reference.items():
        assert state[k].dtype == v.dtype and torch.equal(state[k], v), k
    built, _ = pf.network_from_training(SHIPPED / role, role)
    assert type(built) is type(model.policy)
    assert built.observation_space == model.observation_space
    assert built.action_space == model.action_space
    for k, v in model.policy._get_constructor_parameters().items():
        if k != "lr_schedule":
            assert built._get_constructor_parameters()[k] == v, k


def test_a_closed_loop_flight_is_identical_with_both_loaders():
    role = "leader"
    runs = []
    for policy in [pf.load_trained(SHIPPED / role, role), pf.load_pickled(SHIPPED / role, role)]:
        short = pf.Policy(
            policy.name, {**policy.env_kwargs, "max_episode_seconds": 20.0}, policy.make_act
        )
        lineup = Lineup.single(seat_of(short, role))
        runs.extend(run_episodes(lineup, "noise3", [5], keep_first_trace=True))
    new, old = runs
    assert new.rmse == old.rmse and new.failure == old.failure and new.duration == old.duration
    assert new.trace.keys() == old.trace.keys()
    for k in new.trace:
        assert np.array_equal(new.trace[k], old.trace[k]), k


def test_the_config_activations_are_the_loaders():
    from tandemlift.train.hyperparameters import PPOConfig

    hints = typing.get_type_hints(PPOConfig)
    assert set(typing.get_args(hints["activation_fn"])) == set(pf.ACTIVATIONS)
    for name in pf.ACTIVATIONS.values():
        assert issubclass(getattr(torch.nn, name), torch.nn.Module)


# --- old folders: refused, trusted ----------------------------------------------------------------


def test_an_old_folder_is_refused_without_trust_and_loads_with_it(tmp_path, capsys):
    folder = copy_folder(tmp_path / "leader", "leader", OLD_FILES)
    with pytest.raises(pf.PolicyLoadError, match=r"old policy folder .*--trust-pickle"):
        pf.load_trained(folder, "leader")
    line = cli_error(capsys, folder, tmp_path)
    assert str(folder) in line and "pickle" in line
    trusted = pf.load_trained(folder, "leader", trust_pickle=True)
    obs = observations(trusted, "leader", 60)
    shipped = pf.load_trained(SHIPPED / "leader", "leader")
    assert actions(trusted, obs).tobytes() == actions(shipped, obs).tobytes()


def test_a_crafted_vecnormalize_pkl_runs_only_behind_trust_pickle(tmp_path, capsys):
    marker = tmp_path / "pwned"
    folder = copy_folder(tmp_path / "leader", "leader", [pf.TRAINING_FILE, "model.zip"])
    (folder / "vecnormalize.pkl").write_bytes(crafted_pickle(marker))
    with pytest.raises(pf.PolicyLoadError):
        pf.load_trained(folder, "leader")
    cli_error(capsys, folder, tmp_path)
    assert not marker.exists()
    # behind the flag the payload does run (so the test's pickle is live), then a clean error
    line = cli_error(capsys, folder, tmp_path, "--trust-pickle")
    assert marker.exists()
    assert f"{folder / 'vecnormalize.pkl'}: holds a NoneType, not a VecNormalize" in line


def test_a_new_folder_never_opens_its_pickles(tmp_path):
    marker = tmp_path / "pwned"
    folder = copy_folder(tmp_path / "leader", "leader", NEW_FILES)
    for f in pf.SB3_FILES:
        (folder / f).write_bytes(crafted_pickle(marker))
    for trust in [False, True]:
        policy = pf.load_trained(folder, "leader", trust_pickle=trust)
        obs = observations(policy, "leader", 20)
        shipped = pf.load_trained(SHIPPED / "leader", "leader")
        assert actions(policy, obs).tobytes() == actions(shipped, obs).tobytes()
    assert not marker.exists()


# --- corrupt or crafted data files ---------------------------------------------------------------


@pytest.fixture
def new_folder(tmp_path) -> Path:
    return copy_folder(tmp_path / "leader", "leader", NEW_FILES)


def refused(folder: Path, file: str, match: str, capsys, tmp_path) -> None:
    """Loading ``folder`` fails naming ``folder/file`` (API and CLI), with ``match``."""
    with pytest.raises(pf.PolicyLoadError, match=match) as e:
        pf.load_trained(folder, "leader")
    assert str(folder / file) in str(e.value) and "\n" not in str(e.value)
    line = cli_error(capsys, folder, tmp_path)
    assert str(folder / file) in line


@pytest.mark.parametrize("torch_format", [False, True], ids=["pickle", "torch_save"])
def test_a_crafted_weights_file_runs_nothing(new_folder, tmp_path, capsys, torch_format):
    marker = tmp_path / "pwned"
    file = new_folder / pf.WEIGHTS_FILE
    if torch_format:
        torch.save({"log_std": _Payload(f"open({str(marker)!r}, 'w').close()")}, file)
    else:
        file.write_bytes(crafted_pickle(marker))
    refused(new_folder, pf.WEIGHTS_FILE, "not a readable weights file", capsys, tmp_path)
    assert not marker.exists()


@pytest.mark.parametrize("keep", [0, 100, 0.5], ids=["empty", "head", "half"])
def test_a_truncated_weights_file(new_folder, tmp_path, capsys, keep):
    file = new_folder / pf.WEIGHTS_FILE
    data = file.read_bytes()
    file.write_bytes(data[: int(keep * len(data)) if isinstance(keep, float) else keep])
    refused(new_folder, pf.WEIGHTS_FILE, "not a readable weights file", capsys, tmp_path)


def _edit_weights(state: dict) -> None:
    state.pop("log_std")


def _widen(state: dict) -> None:
    state["action_net.weight"] = torch.zeros(2, 32)


def _nan(state: dict) -> None:
    state["action_net.bias"] = torch.tensor([float("nan"), 0.0])


def _double(state: dict) -> None:
    state["action_net.bias"] = state["action_net.bias"].double()


def _not_tensor(state: dict) -> None:
    state["action_net.bias"] = [0.0, 0.0]


@pytest.mark.parametrize(
    "edit,match",
    [
        (_edit_weights, r"missing: log_std"),
        (
            _widen,
            r"action_net\.weight is torch\.float32 \(2, 32\).* needs torch\.float32 \(2, 64\)",
        ),
        (_nan, r"non-finite"),
        (_double, r"float64"),
        (_not_tensor, r"is a list, not a tensor"),
        (lambda s: s.update(extra=torch.zeros(1)), r"unexpected: extra"),
    ],
    ids=["missing_key", "wrong_shape", "nan", "wrong_dtype", "not_tensor", "extra_key"],
)
def test_weights_that_do_not_fit_the_network(new_folder, tmp_path, capsys, edit, match):
    file = new_folder / pf.WEIGHTS_FILE
    state = torch.load(file, weights_only=True)
    edit(state)
    torch.save(state, file)
    refused(new_folder, pf.WEIGHTS_FILE, match, capsys, tmp_path)


def test_weights_of_another_architecture(new_folder, tmp_path, capsys):
    record = json.loads((new_folder / pf.TRAINING_FILE).read_text())
    record["config"]["ppo"]["net_arch"] = [32, 32]
    (new_folder / pf.TRAINING_FILE).write_text(json.dumps(record))
    refused(new_folder, pf.WEIGHTS_FILE, r"needs torch\.float32 \(32, 24\)", capsys, tmp_path)


def _norm(edit):
    def apply(data: dict) -> dict:
        edit(data)
        return data

    return apply


NORMALIZATION_CASES = {
    "not_json": ("{not json", r"not valid JSON"),
    "list": ("[1, 2]", r"must be a JSON object"),
    "nan_literal": (None, r"not valid JSON .*NaN"),
    "missing_key": (_norm(lambda d: d.pop("epsilon")), r"missing: \['epsilon'\]"),
    "extra_key": (_norm(lambda d: d.update(scale=2)), r"unexpected: \['scale'\]"),
    "short_mean": (
        _norm(lambda d: d["obs_rms"].update(mean=[0.0] * 3)),
        r"obs_rms\.mean must be a list of 24 finite numbers .* it has 3 values",
    ),
    "var_not_list": (_norm(lambda d: d["obs_rms"].update(var=1.0)), r"obs_rms\.var .* a float"),
    "string_in_mean": (
        _norm(lambda d: d["obs_rms"]["mean"].__setitem__(0, "0.1")),
        r"obs_rms\.mean must be a list of 24 finite numbers",
    ),
    "negative_var": (
        _norm(lambda d: d["obs_rms"]["var"].__setitem__(2, -1.0)),
        r"obs_rms\.var has negative values",
    ),
    "rms_keys": (_norm(lambda d: d["ret_rms"].pop("count")), r"ret_rms must have the keys"),
    "format": (_norm(lambda d: d.update(format=2)), r"format 2 is not 1"),
    "norm_obs_type": (_norm(lambda d: d.update(norm_obs="yes")), r"norm_obs must be true or"),
    "clip_zero": (_norm(lambda d: d.update(clip_obs=0)), r"clip_obs must be a positive number"),
}


@pytest.mark.parametrize("case", list(NORMALIZATION_CASES))
def test_a_malformed_normalization_json(new_folder, tmp_path, capsys, case):
    edit, match = NORMALIZATION_CASES[case]
    file = new_folder / pf.NORMALIZATION_FILE
    if isinstance(edit, str):
        file.write_text(edit)
    elif edit is None:
        file.write_text(file.read_text().replace("10.0", "NaN", 1))
    else:
        file.write_text(json.dumps(edit(json.loads(file.read_text()))))
    refused(new_folder, pf.NORMALIZATION_FILE, match, capsys, tmp_path)


def _config(section: str, **values):
    """An edit of training.json that sets ``values`` in ``config.<section>``."""
    return _norm(lambda d: d["config"][section].update(values))


TRAINING_CASES = {
    "not_json": (lambda d: "oops", r"not valid JSON"),
    "no_net_arch": (
        lambda d: d["config"]["ppo"].pop("net_arch") and d,
        r"no 'config\.ppo\.net_arch'",
    ),
    "bad_net_arch": (
        _config("ppo", net_arch=[64, 0]),
        r"net_arch must be a list of positive integers",
    ),
    "policy": (_config("ppo", policy="CnnPolicy"), r"'CnnPolicy' is not supported"),
    "activation": (
        _config("ppo", activation_fn="gelu"),
        r"activation_fn 'gelu' is not one of tanh, relu",
    ),
    "env_id": (_config("env", id="CartPole-v1"), r"config\.env\.id 'CartPole-v1' is not one of"),
    "env_setting": (_config("env", action_mode="sideways"), r"its env settings .* are refused"),
    "no_config": (lambda d: {"command": "x"}, r"no 'config\.env'"),
}


@pytest.mark.parametrize("case", list(TRAINING_CASES))
def test_a_malformed_training_json(new_folder, tmp_path, capsys, case):
    edit, match = TRAINING_CASES[case]
    file = new_folder / pf.TRAINING_FILE
    out = edit(json.loads(file.read_text()))
    file.write_text(out if isinstance(out, str) else json.dumps(out))
    refused(new_folder, pf.TRAINING_FILE, match, capsys, tmp_path)


@pytest.mark.parametrize("missing", NEW_FILES)
def test_a_missing_file(new_folder, tmp_path, capsys, missing):
    (new_folder / missing).unlink()
    with pytest.raises(pf.PolicyFileNotFoundError, match="missing") as e:
        pf.load_trained(new_folder, "leader")
    assert isinstance(e.value, FileNotFoundError) and isinstance(e.value, ValueError)
    assert str(new_folder / missing) in str(e.value)
    assert str(new_folder / missing) in cli_error(capsys, new_folder, tmp_path)


def test_a_missing_or_empty_folder(tmp_path, capsys):
    with pytest.raises(FileNotFoundError, match="no PPO model"):
        pf.load_trained(tmp_path / "nowhere", "leader")
    (tmp_path / "empty").mkdir()
    assert "no PPO model" in cli_error(capsys, tmp_path / "empty", tmp_path)


def test_the_wrong_role_is_refused(new_folder):
    with pytest.raises(pf.PolicyLoadError, match="trained for TandemLift/Leader-v0, not the"):
        pf.load_trained(new_folder, "follower")


def test_the_cli_process_exits_2_with_one_line_and_runs_nothing(tmp_path):
    marker = tmp_path / "pwned"
    folder = copy_folder(tmp_path / "leader", "leader", NEW_FILES)
    (folder / pf.WEIGHTS_FILE).write_bytes(crafted_pickle(marker))
    cmd = [sys.executable, "-m", "tandemlift.cli", "evaluate", "--role", "leader"]
    cmd += ["--policy", str(folder), "--out", str(tmp_path / "out"), "--quiet"]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
    assert f"{folder / pf.WEIGHTS_FILE}: not a readable weights file" in done.stderr
    assert not marker.exists()
