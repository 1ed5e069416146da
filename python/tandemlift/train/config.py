"""The training config of :mod:`tandemlift.train.ppo`: one frozen dataclass per TOML table.

A config file (``train/configs/*.toml``) has the tables ``[env]``, ``[ppo]``, ``[log]`` and
``[reward]``; every key is a field below or in :mod:`tandemlift.train.hyperparameters`
(``[ppo]``, shared with the team trainer), with its type, its unit and its default. The
defaults live there and only there: a key left out of a file takes the field's default. ``[env]
id`` and ``[ppo] total_timesteps`` have none and must be given; a table whose keys all have
defaults may be left out. An unknown table, an unknown key, a missing required key or a value of
the wrong type is a ``ValueError`` that names the table and the key (the rules:
:mod:`tandemlift.train.tables`).

    cfg = TrainConfig.from_toml("train/configs/leader.toml")
    cfg.ppo.gamma              # 0.99
    cfg.env.env_kwargs()       # the keywords for tandemlift.envs.make_sb3_vec_env
    cfg.to_dict()              # plain dict (JSON/TOML shape) for training.json

Imports neither SB3 nor torch: a config is checked before any training library loads.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

from tandemlift.train.hyperparameters import PPOConfig
from tandemlift.train.tables import Document, Table


@dataclass(frozen=True)
class EnvConfig(Table):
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
class LogConfig(Table):
    """``[log]``: what the run writes besides the final model."""

    TABLE: ClassVar[str] = "log"

    checkpoint_every: int = 0
    """Save a checkpoint every this many agent steps (timesteps); 0: none."""


@dataclass(frozen=True)
class RewardConfig(Table):
    """``[reward]``: terms the trainer adds to the env's reward of every agent it trains
    (``[env] team_reward`` picks that reward), from the ground-truth global state
    (``NativeVecEnv.states``: what a critic may read, never the policy's observation). Every
    term is off by default. Shared by ``tandemlift.train.ppo`` and ``tandemlift.train.team``; the
    terms are computed by ``tandemlift.train.reward_terms``."""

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


@dataclass(frozen=True)
class TrainConfig(Document):
    """A whole training config: one field per TOML table."""

    env: EnvConfig
    """``[env]`` (required: it has ``id``)."""
    ppo: PPOConfig
    """``[ppo]`` (required: it has ``total_timesteps``)."""
    log: LogConfig = field(default_factory=LogConfig)
    """``[log]`` (optional)."""
    reward: RewardConfig = field(default_factory=RewardConfig)
    """``[reward]`` (optional; every term off by default)."""

    TABLES: ClassVar[dict[str, type[Table]]] = {
        "env": EnvConfig,
        "ppo": PPOConfig,
        "log": LogConfig,
        "reward": RewardConfig,
    }
