"""The config of :mod:`tandemlift.train.clone`: :mod:`tandemlift.train.config`'s ``[env]``,
``[ppo]``, ``[log]`` and ``[reward]`` tables and a ``[clone]`` table for behaviour cloning and
DAgger.

``[env]`` is the env the policy flies (normally ``action_mode = "replace"`` below the payload
force); ``[ppo]`` describes the network (``net_arch``, ``activation_fn``, ``log_std_init``,
``normalize_obs``), and its ``total_timesteps`` is the budget of an optional PPO fine-tune from
the cloned weights (0: none) with the rest of its hyperparameters. Every key, its type and its
default is a field below or in :mod:`tandemlift.train.config`; an unknown or mistyped key is an
error.

Imports neither SB3 nor torch: a config is checked before any training library loads.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from tandemlift.train.config import EnvConfig, LogConfig, RewardConfig
from tandemlift.train.env_tables import EnvKeywords
from tandemlift.train.hyperparameters import PPOConfig
from tandemlift.train.tables import Document, Table


@dataclass(frozen=True)
class CloneTable(Table):
    """``[clone]``: the flights that collect the stack's commands and the supervised fits."""

    TABLE: ClassVar[str] = "clone"

    episode_seed: int = 1000
    """Seed of the first collection episode; sub-env ``i`` starts at ``episode_seed + i`` and
    each later episode draws its seed from its sub-env's stream."""
    expert_steps: int = 200_000
    """Agent steps (summed over the sub-envs) flown by the stack's own command before the first
    fit; their observations also fix the observation normalisation."""
    expert_noise: float = 0.0
    """Standard deviation of Gaussian noise added to the flown command in the expert flights
    (action units; the label stays the clean command): widens the states seen around the
    stack's trajectory."""
    dagger_rounds: int = 4
    """DAgger rounds after the first fit: fly, label every visited state with the stack's
    command, add to the data, refit (count; 0: behaviour cloning only)."""
    dagger_steps: int = 100_000
    """Agent steps (summed over the sub-envs) flown in each DAgger round."""
    dagger_beta: float = 0.5
    """Round k (from 1) flies the stack's command with probability ``dagger_beta ** k`` per
    sub-env and step, else the learned policy's deterministic action (in [0, 1])."""
    epochs: int = 10
    """Passes over all the data collected so far in each fit (count)."""
    batch_size: int = 1024
    """Minibatch size of the fits (samples)."""
    learning_rate: float = 1e-3
    """Adam step size of the fits."""

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("expert_steps", "epochs", "batch_size"):
            if getattr(self, name) <= 0:
                raise ValueError(f"[clone] {name}: must be positive, got {getattr(self, name)}")
        for name in ("dagger_rounds", "dagger_steps"):
            if getattr(self, name) < 0:
                raise ValueError(f"[clone] {name}: must be >= 0, got {getattr(self, name)}")
        if not 0.0 <= self.dagger_beta <= 1.0:
            raise ValueError(f"[clone] dagger_beta: must be in [0, 1], got {self.dagger_beta}")
        if not self.expert_noise >= 0.0:
            raise ValueError(f"[clone] expert_noise: must be >= 0, got {self.expert_noise}")
        if not self.learning_rate > 0.0:
            raise ValueError(f"[clone] learning_rate: must be positive, got {self.learning_rate}")


@dataclass(frozen=True)
class CloneConfig(EnvKeywords, Document):
    """A whole cloning config: one field per TOML table."""

    env: EnvConfig
    """``[env]`` (required: it has ``id``)."""
    ppo: PPOConfig
    """``[ppo]`` (required: ``total_timesteps`` is the fine-tune's budget, 0 for none)."""
    clone: CloneTable = field(default_factory=CloneTable)
    """``[clone]`` (optional)."""
    log: LogConfig = field(default_factory=LogConfig)
    """``[log]`` (optional; checkpoints of the fine-tune)."""
    reward: RewardConfig = field(default_factory=RewardConfig)
    """``[reward]`` (optional; terms added to the fine-tune's reward, as in
    :mod:`tandemlift.train.ppo`)."""

    TABLES: ClassVar[dict[str, type[Table]]] = {
        "env": EnvConfig,
        "ppo": PPOConfig,
        "clone": CloneTable,
        "log": LogConfig,
        "reward": RewardConfig,
    }
