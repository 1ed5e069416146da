"""The training config of ``train/train_ppo.py``: one frozen dataclass per TOML table.

A config file (``train/configs/*.toml``) has the tables ``[env]``, ``[ppo]``, ``[log]`` and
``[reward]``; every key is a field below, with its type, its unit and its default. The
defaults live here and only here: a key left out of a file takes the field's default. ``[env]
id`` and ``[ppo] total_timesteps`` have none and must be given; a table whose keys all have
defaults may be left out. An unknown table, an unknown key, a missing required key or a value of
the wrong type is a ``ValueError`` that names the table and the key (an integer is accepted for
a float; a boolean is not an integer).

    cfg = TrainConfig.from_toml("train/configs/leader.toml")
    cfg.ppo.gamma              # 0.99
    cfg.env.env_kwargs()       # the keywords for tandemlift.envs.make_sb3_vec_env
    cfg.to_dict()              # plain dict (JSON/TOML shape) for training.json

Needs only the standard library (and ``tomli`` on Python 3.10), not tandemlift or SB3.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Literal, TypeVar

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, from PyPI (requirements.txt)
    import tomli as tomllib


class _Table:
    """Shared by the table dataclasses: type checking on construction, parsing a TOML table."""

    TABLE: ClassVar[str]
    """The TOML table's name, for error messages."""

    def __post_init__(self) -> None:
        # Runs on every construction (from_dict, direct, dataclasses.replace): checks each field's
        # type and normalises it (int -> float for float fields, list -> tuple for lists).
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):
            value = _check(getattr(self, f.name), hints[f.name], f"[{self.TABLE}] {f.name}")
            object.__setattr__(self, f.name, value)

    @classmethod
    def from_table(cls, table: Any) -> Any:
        """Builds the dataclass from one TOML table (a mapping of key to value)."""
        if not isinstance(table, Mapping):
            raise ValueError(f"[{cls.TABLE}] must be a table, got {type(table).__name__}")
        names = [f.name for f in dataclasses.fields(cls)]
        for key in table:
            if key not in names:
                raise ValueError(
                    f"unknown key {key!r} in [{cls.TABLE}] (known keys: {', '.join(names)})"
                )
        for key in _required(cls):
            if key not in table:
                raise ValueError(f"missing key {key!r} in [{cls.TABLE}]")
        return cls(**table)


def _required(cls: type) -> list[str]:
    """The fields of a table dataclass without a default."""
    return [
        f.name
        for f in dataclasses.fields(cls)
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
    ]


def _describe(tp: Any) -> str:
    if tp is bool:
        return "a boolean"
    if tp is int:
        return "an integer"
    if tp is float:
        return "a number"
    if tp is str:
        return "a string"
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin is tuple:
        return f"a list of {_describe(args[0]).split(' ', 1)[1]}s"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in args if a is not type(None))
    return str(tp)  # pragma: no cover - every field's type is handled above


def _check(value: Any, tp: Any, where: str) -> Any:
    """``value`` as type ``tp`` (int -> float, list -> tuple), or a ValueError naming ``where``."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    ok = False
    if tp is bool:
        ok = isinstance(value, bool)
    elif tp is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif tp is float:
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        value = float(value) if ok else value
    elif tp is str:
        ok = isinstance(value, str)
    elif origin is Literal:
        # type(a) is type(value): True == 1, but a boolean is not the integer 1 here
        ok = any(type(a) is type(value) and a == value for a in args)
    elif origin is tuple and len(args) == 2 and args[1] is Ellipsis:
        if isinstance(value, (list, tuple)):
            return tuple(_check(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
    elif origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        for a in args:
            if a is not type(None):
                try:
                    return _check(value, a, where)
                except ValueError:
                    pass
    else:  # pragma: no cover - a field of a type this checker does not know
        raise TypeError(f"{where}: unsupported field type {tp!r}")
    if not ok:
        raise ValueError(f"{where}: expected {_describe(tp)}, got {type(value).__name__} {value!r}")
    return value


@dataclass(frozen=True)
class EnvConfig(_Table):
    """``[env]``: which environment, how many copies, and its keywords.

    Every field but ``id`` and ``n_envs`` is passed as a keyword to
    ``tandemlift.envs.make_sb3_vec_env`` (see :meth:`env_kwargs`); their defaults are the
    environment's own, from the Rust core's ``tandemlift._core.env_keywords()``
    (``tests/test_train_config.py`` checks that they agree, and that each keyword's docstring
    here is the core's own text), so leaving a key out behaves as not passing it.
    """

    TABLE: ClassVar[str] = "env"

    id: str
    """Gymnasium id: ``"TandemLift/Leader-v0"`` or ``"TandemLift/Follower-v0"`` (required)."""
    n_envs: int = 8
    """Parallel sub-environments in the native batch (count)."""
    scenario: str = "figure8"
    """a named scenario (`tandemlift list`), a .toml scenario file with a [task], or
    `random` (training: random waypoints, payload and disturbance row drawn from each
    reset's seed)"""
    action_mode: Literal["replace", "residual"] = "replace"
    """`replace` (the action is the force) or `residual` (added to the baseline's force)"""
    action_level: Literal["payload_force", "acceleration", "ctbr", "rotor_thrusts"] = (
        "payload_force"
    )
    """where the action enters the UAV's stack: `payload_force` (the horizontal force on the
    payload, 2 numbers), `acceleration` (thrust-vector acceleration and yaw rate into the
    geometric controller), `ctbr` (collective thrust and body rates into the body-rate law) or
    `rotor_thrusts` (four rotor thrusts into the motors)"""
    level_residual_fraction: float = 0.1
    """below `payload_force`: the `residual` range of each component, as a fraction of half
    its `replace` range"""
    action_repeat: int = 5
    """control periods of the action level per step, 1..=10000: outer periods (10 ms) for
    `payload_force` and `acceleration`, inner periods (2 ms) for `ctbr` and `rotor_thrusts`"""
    max_episode_seconds: float | None = None
    """truncate after this much simulated time [s]; None: the scenario's end"""
    team_reward: bool = False
    """follower: average its reward with the leader's tracking terms"""
    privileged: bool = False
    """ground-truth observations in the same layout (ablations only)"""

    def env_kwargs(self) -> dict[str, Any]:
        """The environment keywords: every field except ``id`` and ``n_envs``."""
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if f.name not in ("id", "n_envs")
        }


@dataclass(frozen=True)
class PPOConfig(_Table):
    """``[ppo]``: Stable-Baselines3 PPO's hyperparameters, the budget and the seed."""

    TABLE: ClassVar[str] = "ppo"

    total_timesteps: int
    """Training budget (agent steps, summed over the sub-environments; required)."""
    policy: str = "MlpPolicy"
    """SB3 policy class name."""
    net_arch: tuple[int, ...] = (64, 64)
    """Hidden layer widths of the policy and value MLPs (units per layer)."""
    activation_fn: Literal["tanh", "relu"] = "tanh"
    """Activation of the hidden layers (SB3's ``activation_fn``: ``torch.nn.Tanh``, its default,
    or ``torch.nn.ReLU``); ``tandemlift evaluate`` rebuilds the network with it."""
    learning_rate: float = 3e-4
    """Adam step size (constant)."""
    n_steps: int = 256
    """Rollout length per sub-environment and update (agent steps)."""
    batch_size: int = 512
    """Minibatch size (samples)."""
    n_epochs: int = 5
    """Passes over each rollout buffer per update (count)."""
    gamma: float = 0.99
    """Discount factor per agent step (also the reward normaliser's)."""
    gae_lambda: float = 0.95
    """GAE bias/variance trade-off (lambda)."""
    clip_range: float = 0.2
    """PPO's clipping of the probability ratio (fraction)."""
    ent_coef: float = 0.0
    """Entropy bonus coefficient in the loss."""
    log_std_init: float = 0.0
    """Initial log standard deviation of the Gaussian actions (natural log, action units)."""
    normalize_obs: bool = True
    """Normalise observations with running statistics (``VecNormalize``; saved with the model)."""
    normalize_reward: bool = True
    """Scale rewards by the running standard deviation of the discounted return."""
    seed: int = 0
    """Seed of the policy's initialisation and of the environments' episode seeds."""


@dataclass(frozen=True)
class LogConfig(_Table):
    """``[log]``: what the run writes besides the final model."""

    TABLE: ClassVar[str] = "log"

    checkpoint_every: int = 0
    """Save a checkpoint every this many agent steps (timesteps); 0: none."""


@dataclass(frozen=True)
class RewardConfig(_Table):
    """``[reward]``: terms the trainer adds to the env's reward of every agent it trains
    (``[env] team_reward`` picks that reward), from the ground-truth global state
    (``NativeVecEnv.states``: what a critic may read, never the policy's observation). Every
    term is off by default. Shared by ``train/train_ppo.py`` and ``train/train_team.py``; the
    terms are computed by ``train/reward_terms.py``."""

    TABLE: ClassVar[str] = "reward"

    yaw_rate_weight: float = 0.0
    """Add ``weight * exp(-(w - w_r)^2 / width^2)`` to the rewards: the payload's true yaw rate
    w against the reference's w_r (the yaw-rate error eta2's main part), from the ground-truth
    state (0: off)."""
    yaw_rate_width: float = 0.2
    """Width of the yaw-rate term (rad/s, positive)."""
    eta2_weight: float = 0.0
    """Add ``weight * exp(-eta2^2 / width^2)`` to the rewards, eta2 = w_d - w the leader's
    yaw-rate error (eq 44: w_d = w_r + v_r k2 y_e + k3 sin theta_e) from the ground-truth state
    and the gains below (0: off)."""
    eta2_width: float = 0.3
    """Width of the eta2 term (rad/s, positive)."""
    eta2_k2: float = 3.202
    """k2 of eq 44 in the eta2 term (default: the ``tuned`` gains of the simulation payload)."""
    eta2_k3: float = 0.89
    """k3 of eq 44 in the eta2 term (default: the ``tuned`` gains of the simulation payload)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        for key in ("yaw_rate_weight", "yaw_rate_width", "eta2_weight", "eta2_width"):
            value = getattr(self, key)
            if not math.isfinite(value):
                raise ValueError(f"[reward] {key}: must be finite, got {value}")
        for key in ("yaw_rate_width", "eta2_width"):
            if getattr(self, key) <= 0.0:
                raise ValueError(f"[reward] {key}: must be positive, got {getattr(self, key)}")

    def any_term(self) -> bool:
        """Whether any term is on (a nonzero weight)."""
        return bool(self.yaw_rate_weight or self.eta2_weight)


class _Document:
    """Shared by the whole-config dataclasses (one field per table, listed in ``TABLES``):
    parsing a TOML document, type checking the tables, back to plain values."""

    TABLES: ClassVar[dict[str, type[_Table]]]
    """Table name -> its dataclass, in the order ``to_dict`` writes them."""

    def __post_init__(self) -> None:
        for name, cls in self.TABLES.items():
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"[{name}]: expected {cls.__name__}, got {getattr(self, name)!r}")

    @classmethod
    def from_dict(cls: type[_D], d: Mapping[str, Any]) -> _D:
        """From a parsed TOML document (or the config recorded in a ``training.json``)."""
        if not isinstance(d, Mapping):
            raise ValueError(f"a config must be a table, got {type(d).__name__}")
        for name in d:
            if name not in cls.TABLES:
                known = ", ".join(f"[{t}]" for t in cls.TABLES)
                raise ValueError(f"unknown table [{name}] (known tables: {known})")
        tables = {}
        for name, table_cls in cls.TABLES.items():
            if name in d:
                tables[name] = table_cls.from_table(d[name])
            elif _required(table_cls):
                raise ValueError(f"missing table [{name}]")
            else:
                tables[name] = table_cls()
        return cls(**tables)

    @classmethod
    def from_toml(cls: type[_D], path: str | Path) -> _D:
        """Reads a TOML config file; a ``ValueError`` (syntax or content) names the file."""
        with open(path, "rb") as f:
            try:
                return cls.from_dict(tomllib.load(f))
            except ValueError as e:  # tomllib.TOMLDecodeError is a ValueError too
                raise ValueError(f"{path}: {e}") from e

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Every table with every key (defaults included) as plain JSON values: tuples become
        lists, an unset optional value is ``None``. ``from_dict(to_dict())`` gives it back."""
        out: dict[str, dict[str, Any]] = {}
        for name in self.TABLES:
            table = getattr(self, name)
            out[name] = {}
            for f in dataclasses.fields(table):
                v = getattr(table, f.name)
                out[name][f.name] = list(v) if isinstance(v, tuple) else v
        return out


_D = TypeVar("_D", bound=_Document)


@dataclass(frozen=True)
class TrainConfig(_Document):
    """A whole training config: one field per TOML table."""

    env: EnvConfig
    """``[env]`` (required: it has ``id``)."""
    ppo: PPOConfig
    """``[ppo]`` (required: it has ``total_timesteps``)."""
    log: LogConfig = field(default_factory=LogConfig)
    """``[log]`` (optional)."""
    reward: RewardConfig = field(default_factory=RewardConfig)
    """``[reward]`` (optional; every term off by default)."""

    TABLES: ClassVar[dict[str, type[_Table]]] = {
        "env": EnvConfig,
        "ppo": PPOConfig,
        "log": LogConfig,
        "reward": RewardConfig,
    }
