"""``tandemlift evaluate``: learned policies against the paper's baseline, under identical
disturbances.

Every policy runs over the same list of (scenario, seed); the seed fixes the sensor noise and the
disturbance streams of the plant (they do not depend on the actions), so every policy meets the
very same disturbance sequence. A policy is ``baseline`` (the paper's controller for the role's
UAV, through the same environment code path: :func:`tandemlift.envs.baseline_policy`) or a policy
folder written by ``train/train_ppo.py`` (below), evaluated with the environment settings of its
``training.json``. ``gains`` (``--gains``; default the environments' own, ``tuned``) picks the
baseline's gain set for every environment of the evaluation: the UAVs the baseline flies, and
the partner of a learned policy.

Outputs in ``--out``: ``episodes.csv`` (one row per policy, scenario and seed), ``summary.csv``
and ``summary.md`` (mean, standard deviation, 95 % confidence interval of the mean and worst case
over seeds of the RMSE of x_e, y_e, theta_e, eta1, eta2, and the failure rate); both CSV files
have a ``gains`` column and ``summary.md`` names the gain set. Plots:
``trajectories_<scenario>.png`` (a scenario file named by its stem; c2 paths of every policy on
the first seed), ``errors_<scenario>.png`` (x_e, y_e against time on the first seed),
``spread.png`` (every seed's RMSE per policy and scenario).

Policy folders
--------------
:func:`load_trained` reads three files, none of them a pickle that can run code:

* ``training.json`` (JSON): the training record. ``config.env`` gives the env id (which must be
  the role's) and the settings carried into the evaluation (``action_mode``, ``action_repeat``,
  ``privileged``); ``config.ppo`` the network: ``policy`` (``MlpPolicy`` only), ``net_arch``,
  ``log_std_init`` and ``activation_fn`` (``tanh``, SB3's default, when a record predates it).
* ``policy.pth``: the network's weights, a ``state_dict`` of float32 tensors, read with
  ``torch.load(weights_only=True)`` (PyTorch's restricted unpickler: tensors and plain containers
  only). They must fill exactly (every key, shape and dtype; finite values) the network
  rebuilt as SB3 PPO builds ``MlpPolicy`` (``ActorCriticPolicy``) from ``config.ppo`` and the
  observation and action spaces of the env.
* ``normalization.json`` (JSON, :func:`normalization_record`): the ``VecNormalize`` settings and
  running statistics (``obs_rms``, ``ret_rms``, ``clip_obs``, ``epsilon``, ...). An observation
  ``x`` is fed as ``clip((x - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)`` (float64, then
  float32) when ``norm_obs``; the action is the Gaussian's mean, clipped to the action space.

A folder may also hold ``model.zip`` and ``vecnormalize.pkl``, SB3's checkpoint for resuming
training, and ``curve.png``, ``checkpoints/``, ``evaluation/``: the loader ignores them. A folder
with only the SB3 pickles (written before this format) is refused; ``python
train/convert_policy.py FOLDER`` converts it once (unpickling it there, so only for a trusted
folder), or ``trust_pickle=True`` (``--trust-pickle``) loads it with :func:`load_pickled`
(``PPO.load`` and ``pickle.load``: runs whatever code the files hold). A missing, truncated or
malformed file is a :class:`PolicyLoadError` (a ``ValueError``; a missing one also a
``FileNotFoundError``) whose one-line message names the file.
"""

from __future__ import annotations

import csv
import inspect
import json
import math
import os
import pickle
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from tandemlift import grid
from tandemlift.envs import ROLES, baseline_policy
from tandemlift.envs._keywords import DEFAULTS

METRICS = ["x_e", "y_e", "theta_e", "eta1", "eta2"]
ENV_IDS = {role: env_id for env_id, role in ROLES.items()}
# Environment settings a trained policy carries over from its training config; the scenario,
# episode length and batch size are the evaluation's own.
_CARRIED = ("action_mode", "action_repeat", "privileged")
#: The baseline's gain set when none is given: the environments' default.
DEFAULT_GAINS: str = DEFAULTS["gains"]


# Student's t 0.975 quantiles for 1..30 degrees of freedom (standard tables).
_T975 = [
    12.706,
    4.303,
    3.182,
    2.776,
    2.571,
    2.447,
    2.365,
    2.306,
    2.262,
    2.228,
    2.201,
    2.179,
    2.160,
    2.145,
    2.131,
    2.120,
    2.110,
    2.101,
    2.093,
    2.086,
    2.080,
    2.074,
    2.069,
    2.064,
    2.060,
    2.056,
    2.052,
    2.048,
    2.045,
    2.042,
]


def scenario_label(scenario: str) -> str:
    """A name for files and plot labels: a named scenario as is, a scenario file by its stem."""
    return Path(scenario).stem if scenario.endswith(".toml") else scenario


def t_quantile_975(dof: int) -> float:
    """0.975 quantile of Student's t: the table up to 30 degrees of freedom, beyond it the
    Cornish-Fisher expansion (under 1e-4 off there)."""
    if dof <= 0:
        return float("nan")
    if dof <= len(_T975):
        return _T975[dof - 1]
    z = 1.959964
    g1 = (z**3 + z) / 4
    g2 = (5 * z**5 + 16 * z**3 + 3 * z) / 96
    g3 = (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / 384
    return z + g1 / dof + g2 / dof**2 + g3 / dof**3


@dataclass
class Policy:
    """A named policy: how to build its env and how to act."""

    name: str
    env_kwargs: dict[str, Any]
    make_act: Callable[[gym.Env], Callable[[np.ndarray], np.ndarray]]


def baseline(role: str) -> Policy:
    return Policy("baseline", {"action_mode": "replace"}, baseline_policy)


# --- Policy folders (see the module docstring) --------------------------------------------------

TRAINING_FILE = "training.json"
WEIGHTS_FILE = "policy.pth"
NORMALIZATION_FILE = "normalization.json"
#: SB3's own files: pickles, opened only by :func:`load_pickled`.
SB3_FILES = ("model.zip", "vecnormalize.pkl")
#: ``format`` of ``normalization.json``.
NORMALIZATION_FORMAT = 1
#: ``[ppo] activation_fn`` -> the ``torch.nn`` class of the hidden layers.
ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU"}
# A training.json written before activation_fn was recorded: train_ppo.py then left SB3's default.
_UNRECORDED_ACTIVATION = "tanh"
_NORM_KEYS = {
    "format",
    "norm_obs",
    "norm_reward",
    "clip_obs",
    "clip_reward",
    "gamma",
    "epsilon",
    "obs_rms",
    "ret_rms",
}
_RMS_KEYS = {"mean", "var", "count"}


class PolicyLoadError(ValueError):
    """A policy folder that cannot be loaded; the message is one line and names the file."""


class PolicyFileNotFoundError(PolicyLoadError, FileNotFoundError):
    """A policy folder, or a file it needs, is missing."""


def _one_line(text: object, limit: int = 240) -> str:
    s = " ".join(str(text).split())
    return s if len(s) <= limit else s[: limit - 3] + "..."


def _reason(exc: BaseException) -> str:
    """``Type: message`` of an exception, on one short line (PyTorch's weights-only refusal
    shortened to its cause)."""
    msg = str(exc)
    if "WeightsUnpickler error:" in msg:
        msg = msg.split("WeightsUnpickler error:", 1)[1].strip().split("\n\n", 1)[0]
        msg = "refused by the weights-only unpickler: " + msg
    return _one_line(f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__)


def _fail(file: Path, what: str) -> PolicyLoadError:
    return PolicyLoadError(_one_line(f"{file}: {what}", 400))


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows")


def _read_json(file: Path) -> Any:
    try:
        text = file.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise PolicyFileNotFoundError(f"{file}: missing") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise _fail(file, f"cannot read it ({_reason(exc)})") from None
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except ValueError as exc:
        raise _fail(file, f"not valid JSON ({_reason(exc)})") from None


def _get(data: Any, key: str, file: Path) -> Any:
    """``data["a"]["b"]`` for ``key="a.b"``, or an error naming the file and the key."""
    for part in key.split("."):
        if not isinstance(data, dict) or part not in data:
            raise _fail(file, f"no {key!r}")
        data = data[part]
    return data


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _env_settings(record: Any, file: Path, folder: Path, role: str) -> tuple[str, dict[str, Any]]:
    """The env id (checked against ``role``) and the settings carried into the evaluation."""
    env_cfg = _get(record, "config.env", file)
    env_id = _get(record, "config.env.id", file)
    if env_id not in ROLES:
        raise _fail(file, f"config.env.id {env_id!r} is not one of {', '.join(ROLES)}")
    if ROLES[env_id] != role:
        raise PolicyLoadError(f"{folder} was trained for {env_id}, not the {role}")
    return env_id, {k: env_cfg[k] for k in _CARRIED if k in env_cfg}


def _network_spec(record: Any, file: Path) -> dict[str, Any]:
    """``net_arch``, ``log_std_init`` and the activation's name from ``config.ppo``."""
    kind = _get(record, "config.ppo.policy", file)
    if kind != "MlpPolicy":
        raise _fail(file, f"config.ppo.policy {kind!r} is not supported (only 'MlpPolicy')")
    net_arch = _get(record, "config.ppo.net_arch", file)
    if not isinstance(net_arch, list) or not all(
        isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in net_arch
    ):
        raise _fail(file, f"config.ppo.net_arch must be a list of positive integers: {net_arch!r}")
    log_std_init = _get(record, "config.ppo.log_std_init", file)
    if not _is_number(log_std_init):
        raise _fail(file, f"config.ppo.log_std_init must be a number: {log_std_init!r}")
    ppo = _get(record, "config.ppo", file)
    activation = ppo["activation_fn"] if "activation_fn" in ppo else _UNRECORDED_ACTIVATION
    if activation not in ACTIVATIONS:
        raise _fail(
            file, f"config.ppo.activation_fn {activation!r} is not one of {', '.join(ACTIVATIONS)}"
        )
    return {"net_arch": net_arch, "log_std_init": float(log_std_init), "activation": activation}


def _spaces(env_id: str, kwargs: dict[str, Any], file: Path) -> tuple[gym.spaces.Box, gym.Space]:
    """The observation and action spaces of the env ``training.json`` describes."""
    try:
        env = gym.make(env_id, **kwargs)
    except Exception as exc:
        raise _fail(file, f"its env settings {kwargs} are refused ({_reason(exc)})") from None
    try:
        obs_space, act_space = env.observation_space, env.action_space
    finally:
        env.close()
    if not (isinstance(obs_space, gym.spaces.Box) and len(obs_space.shape) == 1):
        raise _fail(file, f"unsupported observation space {obs_space}")  # pragma: no cover
    return obs_space, act_space


def network_from_training(folder: Path, role: str) -> tuple[Any, dict[str, Any]]:
    """The untrained network ``folder/training.json`` describes, built as SB3's PPO builds its
    ``MlpPolicy`` (``PPO.policy_aliases["MlpPolicy"]``, ``ActorCriticPolicy``) for the spaces of
    the env, in evaluation mode; and the env settings carried into the evaluation."""
    import torch
    from stable_baselines3 import PPO

    file = Path(folder) / TRAINING_FILE
    record = _read_json(file)
    env_id, kwargs = _env_settings(record, file, Path(folder), role)
    spec = _network_spec(record, file)
    obs_space, act_space = _spaces(env_id, kwargs, file)
    policy = PPO.policy_aliases["MlpPolicy"](
        obs_space,
        act_space,
        lambda _progress: 0.0,  # the optimizer's learning rate: never used here
        net_arch=list(spec["net_arch"]),
        activation_fn=getattr(torch.nn, ACTIVATIONS[spec["activation"]]),
        log_std_init=spec["log_std_init"],
    )
    policy.set_training_mode(False)
    return policy, kwargs


def _load_weights(file: Path, policy: Any) -> None:
    """Fills ``policy`` from ``file`` (``torch.load(weights_only=True)``), checking every key,
    shape and dtype against the network and that every value is finite."""
    import torch

    if not file.is_file():
        raise PolicyFileNotFoundError(f"{file}: missing")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # e.g. on the pickle protocol of a foreign file
            state = torch.load(file, map_location="cpu", weights_only=True)
    except Exception as exc:
        raise _fail(file, f"not a readable weights file ({_reason(exc)})") from None
    if not isinstance(state, dict) or not all(isinstance(k, str) for k in state):
        raise _fail(file, f"not a state_dict (a {type(state).__name__})")
    expected = policy.state_dict()
    missing = [k for k in expected if k not in state]
    unexpected = [k for k in state if k not in expected]
    if missing or unexpected:
        raise _fail(
            file,
            f"its keys do not fit the network of {TRAINING_FILE} "
            f"(missing: {', '.join(missing) or '-'}; unexpected: {', '.join(unexpected) or '-'})",
        )
    for key, want in expected.items():
        got = state[key]
        if not isinstance(got, torch.Tensor):
            raise _fail(file, f"{key} is a {type(got).__name__}, not a tensor")
        if tuple(got.shape) != tuple(want.shape) or got.dtype != want.dtype:
            raise _fail(
                file,
                f"{key} is {got.dtype} {tuple(got.shape)}, the network of {TRAINING_FILE} "
                f"needs {want.dtype} {tuple(want.shape)}",
            )
        if not bool(torch.isfinite(got).all()):
            raise _fail(file, f"{key} holds non-finite values")
    policy.load_state_dict(state, strict=True)


@dataclass(frozen=True)
class _Normalization:
    """The observation normalisation of ``normalization.json``."""

    norm_obs: bool
    mean: np.ndarray  # float64
    var: np.ndarray  # float64
    epsilon: float
    clip_obs: float


def _rms(data: dict[str, Any], name: str, size: int | None, file: Path) -> tuple[Any, Any]:
    """``mean`` and ``var`` of a running-statistics entry, checked (lists of ``size`` numbers,
    or numbers when ``size`` is None; ``var >= 0``; ``count >= 0``)."""
    rms = data[name]
    if not isinstance(rms, dict) or set(rms) != _RMS_KEYS:
        got = sorted(rms) if isinstance(rms, dict) else type(rms).__name__
        raise _fail(file, f"{name} must have the keys {sorted(_RMS_KEYS)}, got {got}")
    if not _is_number(rms["count"]) or rms["count"] < 0:
        raise _fail(file, f"{name}.count must be a non-negative number: {rms['count']!r}")
    out = []
    for key in ("mean", "var"):
        v = rms[key]
        if size is None and not _is_number(v):
            raise _fail(file, f"{name}.{key} must be a number: {_one_line(repr(v), 60)}")
        if size is not None and not (
            isinstance(v, list) and len(v) == size and all(_is_number(x) for x in v)
        ):
            has = f"{len(v)} values" if isinstance(v, list) else f"a {type(v).__name__}"
            raise _fail(
                file,
                f"{name}.{key} must be a list of {size} finite numbers (the size of the "
                f"environment's observation); it has {has}",
            )
        out.append(np.asarray(v, dtype=np.float64))
    if (out[1] < 0).any():
        raise _fail(file, f"{name}.var has negative values")
    return out[0], out[1]


def _load_normalization(file: Path, obs_size: int) -> _Normalization:
    data = _read_json(file)
    if not isinstance(data, dict):
        raise _fail(file, f"must be a JSON object, not {type(data).__name__}")
    if set(data) != _NORM_KEYS:
        missing = sorted(_NORM_KEYS - set(data))
        unexpected = sorted(set(data) - _NORM_KEYS)
        raise _fail(file, f"wrong keys (missing: {missing}; unexpected: {unexpected})")
    if data["format"] != NORMALIZATION_FORMAT:
        raise _fail(file, f"format {data['format']!r} is not {NORMALIZATION_FORMAT}")
    for key in ("norm_obs", "norm_reward"):
        if not isinstance(data[key], bool):
            raise _fail(file, f"{key} must be true or false: {data[key]!r}")
    for key in ("clip_obs", "clip_reward", "epsilon"):
        if not _is_number(data[key]) or data[key] <= 0:
            raise _fail(file, f"{key} must be a positive number: {data[key]!r}")
    if not _is_number(data["gamma"]):
        raise _fail(file, f"gamma must be a number: {data['gamma']!r}")
    mean, var = _rms(data, "obs_rms", obs_size, file)
    _rms(data, "ret_rms", None, file)
    return _Normalization(
        data["norm_obs"], mean, var, float(data["epsilon"]), float(data["clip_obs"])
    )


def _acting(
    predict: Callable[..., tuple[Any, Any]], norm: _Normalization | None
) -> Callable[[gym.Env], Callable[[np.ndarray], np.ndarray]]:
    """A ``Policy.make_act`` over SB3's ``predict``: the pickle-free loader and the pickled one
    must act bit for bit alike, so both normalise through this one copy of
    ``VecNormalize.normalize_obs``'s arithmetic (``None``: no normalisation)."""

    def make_act(_env: gym.Env):
        def act(obs: np.ndarray) -> np.ndarray:
            x = np.asarray(obs, np.float32)
            if norm is not None and norm.norm_obs:
                x = np.clip(
                    (x - norm.mean) / np.sqrt(norm.var + norm.epsilon),
                    -norm.clip_obs,
                    norm.clip_obs,
                ).astype(np.float32)
            action, _ = predict(x, deterministic=True)
            return np.asarray(action, np.float32)

        return act

    return make_act


def load_trained(path: Path, role: str, trust_pickle: bool = False) -> Policy:
    """A PPO policy folder written by ``train/train_ppo.py`` (or converted by
    ``train/convert_policy.py``), read without unpickling anything (module docstring). A folder
    with only SB3's pickles is refused unless ``trust_pickle`` (then :func:`load_pickled`)."""
    path = Path(path)
    if not path.exists():
        raise PolicyFileNotFoundError(f"no PPO model at {path}")
    folder = path if path.is_dir() else path.parent
    if not any((folder / f).exists() for f in (WEIGHTS_FILE, NORMALIZATION_FILE)):
        if trust_pickle:
            return load_pickled(path, role)
        pickles = [f for f in SB3_FILES if (folder / f).exists()]
        if pickles:
            raise PolicyLoadError(
                f"{folder} is an old policy folder ({' and '.join(pickles)} only: pickles, which "
                f"run code when loaded); convert it once with `python train/convert_policy.py "
                f"{folder}` if you trust it, or pass --trust-pickle (trust_pickle=True)"
            )
        raise PolicyFileNotFoundError(
            f"no PPO model at {folder} (no {WEIGHTS_FILE} and {NORMALIZATION_FILE})"
        )
    for f in (TRAINING_FILE, WEIGHTS_FILE, NORMALIZATION_FILE):
        if not (folder / f).is_file():
            raise PolicyFileNotFoundError(f"{folder / f}: missing")
    policy, kwargs = network_from_training(folder, role)
    norm = _load_normalization(folder / NORMALIZATION_FILE, policy.observation_space.shape[0])
    _load_weights(folder / WEIGHTS_FILE, policy)

    return Policy(folder.name or folder.resolve().name, kwargs, _acting(policy.predict, norm))


def load_pickled(path: Path, role: str) -> Policy:
    """The loader of SB3's own files (``model.zip`` through ``PPO.load``, ``vecnormalize.pkl``
    through ``pickle.load``): **runs whatever code they hold**, so only for folders you trust;
    :func:`load_trained` uses it for an old folder with ``trust_pickle=True``. ``path`` is the
    folder or its model file."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    path = Path(path)
    model_file = path / "model.zip" if path.is_dir() else path
    folder = model_file.parent
    if not model_file.exists():
        raise PolicyFileNotFoundError(f"no PPO model at {model_file}")
    file = folder / TRAINING_FILE
    _, kwargs = _env_settings(_read_json(file), file, folder, role)
    try:
        model = PPO.load(model_file, device="cpu")
    except Exception as exc:
        raise _fail(model_file, f"SB3 cannot load it ({_reason(exc)})") from None
    norm = None
    norm_file = folder / "vecnormalize.pkl"
    if norm_file.exists():
        try:
            with open(norm_file, "rb") as f:
                norm = pickle.load(f)
        except Exception as exc:
            raise _fail(norm_file, f"cannot unpickle it ({_reason(exc)})") from None
        if not isinstance(norm, VecNormalize):
            raise _fail(norm_file, f"holds a {type(norm).__name__}, not a VecNormalize")

    stats = None
    if norm is not None:
        rms = norm.obs_rms
        stats = _Normalization(norm.norm_obs, rms.mean, rms.var, norm.epsilon, norm.clip_obs)
    return Policy(folder.name or folder.resolve().name, kwargs, _acting(model.predict, stats))


def normalization_record(vecnormalize: Any | None, obs_size: int) -> dict[str, Any]:
    """``normalization.json``'s content: the settings and running statistics of an SB3
    ``VecNormalize`` over flat observations of ``obs_size`` values (float64, exact in JSON), or,
    for ``None``, no normalisation (``VecNormalize``'s default settings, empty statistics)."""
    from stable_baselines3.common.vec_env import VecNormalize

    def floats(a: Any) -> list[float]:
        return [float(x) for x in np.asarray(a, np.float64)]

    if vecnormalize is None:
        init = inspect.signature(VecNormalize.__init__).parameters
        return {
            "format": NORMALIZATION_FORMAT,
            "norm_obs": False,
            "norm_reward": False,
            **{k: float(init[k].default) for k in ("clip_obs", "clip_reward", "gamma", "epsilon")},
            "obs_rms": {"mean": [0.0] * obs_size, "var": [1.0] * obs_size, "count": 0.0},
            "ret_rms": {"mean": 0.0, "var": 1.0, "count": 0.0},
        }
    v = vecnormalize
    if not isinstance(v, VecNormalize):
        raise TypeError(f"expected a VecNormalize, got {type(v).__name__}")
    if np.shape(v.obs_rms.mean) != (obs_size,):
        raise ValueError(
            f"the observation statistics have shape {np.shape(v.obs_rms.mean)}, not ({obs_size},)"
        )
    return {
        "format": NORMALIZATION_FORMAT,
        "norm_obs": bool(v.norm_obs),
        "norm_reward": bool(v.norm_reward),
        "clip_obs": float(v.clip_obs),
        "clip_reward": float(v.clip_reward),
        "gamma": float(v.gamma),
        "epsilon": float(v.epsilon),
        "obs_rms": {
            "mean": floats(v.obs_rms.mean),
            "var": floats(v.obs_rms.var),
            "count": float(v.obs_rms.count),
        },
        "ret_rms": {
            "mean": float(v.ret_rms.mean),
            "var": float(v.ret_rms.var),
            "count": float(v.ret_rms.count),
        },
    }


def _write_atomically(file: Path, write: Callable[[Any], None]) -> None:
    tmp = file.with_name(file.name + ".tmp")
    try:
        with open(tmp, "wb") as f:
            write(f)
        os.replace(tmp, file)
    finally:
        tmp.unlink(missing_ok=True)


def save_policy(folder: Path, policy: Any, vecnormalize: Any | None) -> list[Path]:
    """Writes the files :func:`load_trained` reads besides ``training.json``: ``policy.pth``
    (the state_dict of ``policy``, an SB3 PPO ``MlpPolicy``) and ``normalization.json`` (of
    ``vecnormalize``, or no normalisation for ``None``). Each file is replaced atomically."""
    import torch
    from stable_baselines3 import PPO

    cls = PPO.policy_aliases["MlpPolicy"]
    if type(policy) is not cls:
        raise TypeError(f"expected SB3 PPO's MlpPolicy ({cls.__name__}), got {type(policy)}")
    folder = Path(folder)
    state = {k: v.detach().cpu().clone() for k, v in policy.state_dict().items()}
    record = normalization_record(vecnormalize, policy.observation_space.shape[0])
    text = json.dumps(record, indent=2, allow_nan=False) + "\n"
    weights, norm = folder / WEIGHTS_FILE, folder / NORMALIZATION_FILE
    _write_atomically(weights, lambda f: torch.save(state, f))
    _write_atomically(norm, lambda f: f.write(text.encode()))
    return [weights, norm]


@dataclass
class Episode:
    policy: str
    scenario: str
    seed: int
    rmse: dict[str, float]
    failure: str | None
    duration: float
    gains: str
    trace: dict[str, np.ndarray] = field(default_factory=dict, repr=False)


def env_kwargs(policy: Policy, scenario: str, gains: str) -> dict[str, Any]:
    """The keywords of ``policy``'s env on ``scenario``: its own settings, the evaluation's
    scenario and gain set, and the trace the metrics need."""
    return {**policy.env_kwargs, "scenario": scenario, "gains": gains, "record_trace": True}


def check_settings(
    role: str, policies: list[Policy], scenarios: list[str], gains: str = DEFAULT_GAINS
) -> None:
    """Builds (and closes) every env the evaluation will use, so that a bad scenario name or
    setting fails at once, with the Rust core's error, before the first episode runs."""
    for p in policies:
        for sc in scenarios:
            gym.make(ENV_IDS[role], **env_kwargs(p, sc, gains)).close()


def run_episode(
    policy: Policy,
    role: str,
    scenario: str,
    seed: int,
    keep_trace: bool,
    gains: str = DEFAULT_GAINS,
) -> Episode:
    env = gym.make(ENV_IDS[role], **env_kwargs(policy, scenario, gains))
    try:
        act = policy.make_act(env)
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(act(obs))
            done = terminated or truncated
        core = env.unwrapped
        m = core.metrics()
        trace = core.trace() if keep_trace else {}
    finally:
        env.close()
    return Episode(
        policy.name,
        scenario,
        seed,
        {k: float(m["rmse"][k]) for k in METRICS},
        m.get("failure"),
        float(m["duration"]),
        gains,
        trace,
    )


def summarise(episodes: list[Episode]) -> list[dict[str, Any]]:
    """One row per (policy, scenario, gains): mean, std, CI95 half-width, worst case, failure
    rate."""
    rows = []
    keys = sorted({(e.policy, e.scenario, e.gains) for e in episodes}, key=lambda k: (k[1], k[0]))
    order = {p: i for i, p in enumerate(dict.fromkeys(e.policy for e in episodes))}
    keys.sort(key=lambda k: (k[1], order[k[0]], k[2]))
    for policy, scenario, gains in keys:
        eps = [
            e
            for e in episodes
            if e.policy == policy and e.scenario == scenario and e.gains == gains
        ]
        n = len(eps)
        row: dict[str, Any] = {"policy": policy, "scenario": scenario, "n": n}
        for m in METRICS:
            v = np.array([e.rmse[m] for e in eps])
            std = float(v.std(ddof=1)) if n > 1 else 0.0
            row[f"{m}_mean"] = float(v.mean())
            row[f"{m}_std"] = std
            row[f"{m}_ci95"] = t_quantile_975(n - 1) * std / math.sqrt(n) if n > 1 else 0.0
            row[f"{m}_worst"] = float(v.max())
        row["failure_rate"] = sum(e.failure is not None for e in eps) / n
        row["gains"] = gains
        rows.append(row)
    return rows


def markdown(rows: list[dict[str, Any]]) -> str:
    head = "| scenario | policy | n | " + " | ".join(f"{m} RMSE" for m in METRICS)
    head += " | failures | worst x_e | worst y_e |"
    lines = [head, "|" + "---|" * (len(METRICS) + 6)]
    for r in rows:
        cells = [
            f"{r[f'{m}_mean']:.3f} ± {r[f'{m}_ci95']:.3f} (sd {r[f'{m}_std']:.3f})" for m in METRICS
        ]
        lines.append(
            f"| {r['scenario']} | {r['policy']} | {r['n']} | "
            + " | ".join(cells)
            + f" | {100 * r['failure_rate']:.0f} % | {r['x_e_worst']:.3f} | {r['y_e_worst']:.3f} |"
        )
    gains = ", ".join(f"`{g}`" for g in dict.fromkeys(r["gains"] for r in rows))
    return (
        "\n".join(lines)
        + "\n\nRMSE in m, rad, m/s, rad/s: mean ± 95 % CI half-width (sd)."
        + f"\nThe baseline's gains (every UAV it flies): {gains}.\n"
    )


def write_outputs(episodes: list[Episode], out: Path) -> list[dict[str, Any]]:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "episodes.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["policy", "scenario", "seed", *METRICS, "failure", "duration", "gains"])
        for e in episodes:
            w.writerow(
                [
                    e.policy,
                    e.scenario,
                    e.seed,
                    *(f"{e.rmse[m]:.6f}" for m in METRICS),
                    e.failure or "",
                    f"{e.duration:.2f}",
                    e.gains,
                ]
            )
    rows = summarise(episodes)
    with open(out / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    (out / "summary.md").write_text(markdown(rows))
    plot(episodes, out)
    return rows


def plot(episodes: list[Episode], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenarios = list(dict.fromkeys(e.scenario for e in episodes))
    policies = list(dict.fromkeys(e.policy for e in episodes))
    for sc in scenarios:
        firsts = [e for e in episodes if e.scenario == sc and e.trace]
        if not firsts:
            continue
        fig, ax = plt.subplots(figsize=(7, 5))
        ax.plot(firsts[0].trace["ref_x"], firsts[0].trace["ref_y"], "k--", lw=1, label="reference")
        for e in firsts:
            ax.plot(e.trace["c2_x"], e.trace["c2_y"], lw=1, label=f"{e.policy} (seed {e.seed})")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(fontsize=8)
        ax.set_title(f"{sc}: c2 trajectories")
        fig.tight_layout()
        fig.savefig(out / f"trajectories_{scenario_label(sc)}.png", dpi=110)
        plt.close(fig)
        fig, axs = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
        for e in firsts:
            axs[0].plot(e.trace["t"], e.trace["x_e"], lw=0.8, label=e.policy)
            axs[1].plot(e.trace["t"], e.trace["y_e"], lw=0.8, label=e.policy)
        axs[0].set_ylabel("x_e [m]")
        axs[1].set_ylabel("y_e [m]")
        axs[1].set_xlabel("t [s]")
        axs[0].legend(fontsize=8)
        fig.suptitle(f"{sc}: tracking errors (seed {firsts[0].seed})")
        fig.tight_layout()
        fig.savefig(out / f"errors_{scenario_label(sc)}.png", dpi=110)
        plt.close(fig)
    fig, axs = plt.subplots(1, len(METRICS), figsize=(3 * len(METRICS), 3.5))
    for ax, m in zip(axs, METRICS, strict=True):
        labels, data = [], []
        for sc in scenarios:
            for p in policies:
                labels.append(f"{sc}\n{p}")
                data.append([e.rmse[m] for e in episodes if e.scenario == sc and e.policy == p])
        ax.boxplot(data)
        ax.set_xticks(range(1, len(labels) + 1), labels, rotation=90, fontsize=6)
        ax.set_title(f"RMSE {m}")
    fig.tight_layout()
    fig.savefig(out / "spread.png", dpi=110)
    plt.close(fig)


@dataclass
class EpisodeJob:
    """One episode of an evaluation grid, as a :mod:`tandemlift.grid` job: everything the episode
    depends on (the seed fixes every random stream), so it flies the same wherever it runs."""

    policy: Policy
    role: str
    scenario: str
    seed: int
    keep_trace: bool
    gains: str = DEFAULT_GAINS

    def run(self) -> Episode:
        return run_episode(
            self.policy, self.role, self.scenario, self.seed, self.keep_trace, self.gains
        )

    def label(self) -> str:
        return f"{self.scenario} seed {self.seed} {self.policy.name}"

    def failed(self, error: str) -> Episode:
        """The row of an episode that did not run to its end (it raised, or its Ray worker kept
        dying): NaN RMSEs and duration, ``failure`` = ``job failed: <error>``. It counts as a
        failure in the tables, so a lost episode cannot pass unseen."""
        rmse = {m: math.nan for m in METRICS}
        return Episode(
            self.policy.name,
            self.scenario,
            self.seed,
            rmse,
            f"job failed: {error}",
            math.nan,
            self.gains,
        )


def episode_jobs(
    role: str,
    policies: list[Policy],
    scenarios: list[str],
    seeds: list[int],
    gains: str = DEFAULT_GAINS,
    keep_traces: bool = True,
) -> list[EpisodeJob]:
    """The evaluation's episodes in table order (scenario, then seed, then policy); the first
    seed of each scenario keeps its trace (for the plots) when ``keep_traces``."""
    return [
        EpisodeJob(p, role, sc, seed, keep_trace=keep_traces and i == 0, gains=gains)
        for sc in scenarios
        for i, seed in enumerate(seeds)
        for p in policies
    ]


def episodes_of(outcome: grid.Outcome) -> list[Episode]:
    """The episodes of a grid's outcome, in job order; a failed job as :meth:`EpisodeJob.failed`."""
    return [r.value if r.ok else r.job.failed(r.error) for r in outcome.results]


def episode_line(e: Episode) -> str:
    """The progress line of a finished episode."""
    return (
        f"{e.scenario} seed {e.seed} {e.policy}: x_e {e.rmse['x_e']:.3f} "
        f"y_e {e.rmse['y_e']:.3f}" + (f" FAILED ({e.failure})" if e.failure else "")
    )


def evaluate(
    role: str,
    policies: list[Policy],
    scenarios: list[str],
    seeds: list[int],
    out: Path | None = None,
    progress: Callable[[str], None] | None = None,
    gains: str = DEFAULT_GAINS,
    ray: str | None = None,
) -> tuple[list[Episode], list[dict[str, Any]]]:
    """Runs every policy on every (scenario, seed), the baseline with gain set ``gains`` in every
    env; writes the outputs when ``out`` is given. Every env's settings are checked (by the Rust
    core) before the first episode runs. ``ray`` (``"local"``, ``"auto"`` or a cluster address)
    runs the episodes as Ray tasks (:mod:`tandemlift.grid`): the same episodes, bit for bit."""
    check_settings(role, policies, scenarios, gains)
    jobs = episode_jobs(role, policies, scenarios, seeds, gains, keep_traces=out is not None)

    def report(result: grid.JobResult, _done: int) -> None:
        e = result.value if result.ok else result.job.failed(result.error)
        progress(episode_line(e))

    outcome = grid.run(jobs, ray=ray, on_result=report if progress else None)
    if outcome.interrupted:
        raise KeyboardInterrupt
    episodes = episodes_of(outcome)
    rows = write_outputs(episodes, out) if out is not None else summarise(episodes)
    return episodes, rows
