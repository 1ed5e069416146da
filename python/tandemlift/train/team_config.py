"""The training config of ``train/train_team.py`` (co-training the leader and the follower with
skrl's MAPPO): one frozen dataclass per TOML table, checked as ``train/config.py`` checks the
single-agent configs (same rules, same error messages).

A config file (``train/configs/team/*.toml``) has the tables ``[env]``, ``[mappo]``,
``[reward]``, ``[init]`` and ``[log]``; every key is a field below, with its type, its unit and
its default, which live here and only here. ``[mappo] total_timesteps`` has none and must be
given; a table whose keys all have defaults may be left out. An unknown table, an unknown key, a
missing required key or a value of the wrong type is a ``ValueError`` naming the table and key.

    cfg = TeamConfig.from_toml("train/configs/team/team.toml")
    cfg.env.env_kwargs()       # the keywords for tandemlift.envs.TeamVectorEnv
    cfg.to_dict()              # plain dict (JSON/TOML shape) for training.json

Team configs live in ``train/configs/team/``, not beside the single-agent ones: every
``train/configs/*.toml`` must be a ``TrainConfig`` (``tests/test_train_config.py``).

Needs only the standard library (and ``tomli`` on Python 3.10), not tandemlift or skrl.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

from config import RewardConfig as RewardConfig  # re-exported: the team's [reward] table
from config import _Document, _Table  # train/config.py (same folder, on sys.path)
from config import tomllib as tomllib  # re-exported: the parser that reads team configs

from tandemlift.roles import ROLES as ROLES  # re-exported: the roles the team trains


@dataclass(frozen=True)
class TeamEnvConfig(_Table):
    """``[env]``: the team batch (``tandemlift.envs.TeamVectorEnv``) and its keywords.

    Every field but ``n_envs`` is passed as a keyword to ``TeamVectorEnv``
    (:meth:`env_kwargs`); the defaults are the environments' own (the Rust core's
    ``env_keywords()``), except ``scenario`` (``random``, the training scenario) and the action
    modes (``residual``, as the shipped single-agent policies)."""

    TABLE: ClassVar[str] = "env"

    n_envs: int = 16
    """Team episodes in the native batch (count)."""
    scenario: str = "random"
    """Scenario name or .toml file (``"random"``: random references, payloads, disturbances)."""
    disturbance: str | None = None
    """``None`` (the scenario's own), ``none``, ``noise1``..``noise3`` or a .toml file."""
    random_ranges: str | None = None
    """A .toml file with the ``random`` scenario's ranges; ``None``: the shipped defaults."""
    leader_action_mode: Literal["replace", "residual"] = "residual"
    """The leader's action: its force (``replace``) or a residual on the baseline's force."""
    follower_action_mode: Literal["replace", "residual"] = "residual"
    """The follower's action, as ``leader_action_mode``."""
    team_reward: bool = False
    """Both agents get the env's shared team reward (the mean of the two agents' own rewards)
    instead of their own (leader: tracking terms; follower: force and sideslip terms)."""
    action_repeat: int = 5
    """Outer control periods (10 ms each) per agent step (count; 5 = 50 ms, 20 Hz)."""
    max_episode_seconds: float | None = 30.0
    """Truncate an episode after this much simulated time (s); unset: the scenario's end."""
    gains: str = "tuned"
    """The baseline's gain set (the part of each UAV the residual is added to)."""
    message_size: int = 0
    """Numbers of each agent's learned message channel (count, 0 to 16; 0: none). More than 0
    needs a ``scenario`` whose World has ``[link] enabled = true``: each actor then has that many
    more outputs (its message) and its observation that many plus one more inputs (the other
    agent's last message and its age)."""

    def env_kwargs(self) -> dict[str, Any]:
        """The environment keywords: every field except ``n_envs``."""
        return {
            f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "n_envs"
        }

    def action_mode(self, role: str) -> str:
        return self.leader_action_mode if role == "leader" else self.follower_action_mode


@dataclass(frozen=True)
class MAPPOConfig(_Table):
    """``[mappo]``: skrl's MAPPO (or IPPO) hyperparameters, the networks, the budget and seed."""

    TABLE: ClassVar[str] = "mappo"

    total_timesteps: int
    """Training budget: team steps summed over the sub-environments (required)."""
    algorithm: Literal["mappo", "ippo"] = "mappo"
    """``mappo``: each critic sees the ground-truth state (CTDE, ``TeamVectorEnv.state()``);
    ``ippo``: each critic sees only its agent's observation. The actors see only their own."""
    net_arch: tuple[int, ...] = (64, 64)
    """Hidden layer widths of each actor (as SB3's ``MlpPolicy`` policy net; units)."""
    critic_net_arch: tuple[int, ...] = (128, 128)
    """Hidden layer widths of each critic (units)."""
    activation_fn: Literal["tanh", "relu"] = "tanh"
    """Activation of the hidden layers (actors and critics)."""
    log_std_init: float = -1.0
    """Initial log standard deviation of the Gaussian actions (natural log, action units)."""
    learning_rate: float = 3e-4
    """Adam step size (constant), actor and critic of each agent."""
    rollouts: int = 256
    """Rollout length per sub-environment and update (agent steps)."""
    mini_batches: int = 8
    """Minibatches per epoch (count; minibatch size = n_envs * rollouts / mini_batches)."""
    learning_epochs: int = 5
    """Passes over each rollout per update (count)."""
    gamma: float = 0.99
    """Discount factor per agent step."""
    gae_lambda: float = 0.95
    """GAE bias/variance trade-off (lambda)."""
    ratio_clip: float = 0.2
    """PPO's clipping of the probability ratio (fraction)."""
    value_clip: float = 0.2
    """Clipping of the value prediction's change (in normalised return units; 0: none)."""
    value_loss_scale: float = 1.0
    """Weight of the value loss."""
    entropy_loss_scale: float = 0.0
    """Entropy bonus coefficient."""
    grad_norm_clip: float = 0.5
    """Global gradient-norm clip (0: none)."""
    kl_threshold: float = 0.0
    """Stop an update's epochs early beyond this approximate KL (0: never)."""
    normalize_obs: bool = True
    """Normalise each actor's observations with running statistics (saved with the policy)."""
    clip_obs: float = 10.0
    """Clip normalised observations to +- this (as SB3's ``VecNormalize``)."""
    normalize_value: bool = True
    """Standardise the critics' targets with running statistics (skrl's value preprocessor)."""
    time_limit_bootstrap: bool = True
    """Bootstrap the value at a truncation from the episode's final observation and state."""
    critic_warmup: int = 0
    """Timesteps at the start during which the actors are frozen and only the critics learn
    (for warm-started actors, whose first updates would otherwise follow a fresh critic's
    noise); 0: none."""
    torch_threads: int = 1
    """PyTorch CPU threads (the env batch uses the cores through rayon)."""
    seed: int = 0
    """Seed of the networks' initialisation, of the sampling and of the env batch (sub-env i
    starts from seed + i)."""


@dataclass(frozen=True)
class InitConfig(_Table):
    """``[init]``: optional warm start of an actor (and its observation normaliser) from a
    single-agent policy folder of the same role and action mode (``train/policies/leader``), or
    a team actor (``train/policies/team/leader``). With a learned channel a folder without one
    fills the actor's flight part: the message inputs' weights and the message outputs start at
    zero (so the actor starts as the folder's policy flies), their statistics at mean 0, variance
    1."""

    TABLE: ClassVar[str] = "init"

    leader: str | None = None
    """Single-agent leader policy folder; ``None``: the actor starts from scratch."""
    follower: str | None = None
    """Single-agent follower policy folder; ``None``: from scratch."""


@dataclass(frozen=True)
class TeamLogConfig(_Table):
    """``[log]``: what the run writes besides the final policies."""

    TABLE: ClassVar[str] = "log"

    checkpoint_every: int = 0
    """Save skrl's whole agent (both actors, critics, optimizers, normalisers) every this many
    timesteps into ``checkpoints/``; 0: only at the end."""
    curve_window: int = 20
    """Episodes averaged per point of the training curve (the last ones finished)."""


@dataclass(frozen=True)
class TeamConfig(_Document):
    """A whole team training config: one field per TOML table."""

    mappo: MAPPOConfig
    """``[mappo]`` (required: it has ``total_timesteps``)."""
    env: TeamEnvConfig = field(default_factory=TeamEnvConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    init: InitConfig = field(default_factory=InitConfig)
    log: TeamLogConfig = field(default_factory=TeamLogConfig)

    TABLES: ClassVar[dict[str, type[_Table]]] = {
        "env": TeamEnvConfig,
        "mappo": MAPPOConfig,
        "reward": RewardConfig,
        "init": InitConfig,
        "log": TeamLogConfig,
    }

    def __post_init__(self) -> None:
        super().__post_init__()
        m = self.mappo
        for key in ("total_timesteps", "rollouts", "mini_batches", "learning_epochs"):
            if getattr(m, key) <= 0:
                raise ValueError(f"[mappo] {key}: must be positive, got {getattr(m, key)}")
        if self.env.n_envs <= 0:
            raise ValueError(f"[env] n_envs: must be positive, got {self.env.n_envs}")
        if (self.env.n_envs * m.rollouts) % m.mini_batches:
            raise ValueError(
                f"[mappo] mini_batches: {m.mini_batches} does not divide a rollout of "
                f"n_envs * rollouts = {self.env.n_envs * m.rollouts} samples"
            )
