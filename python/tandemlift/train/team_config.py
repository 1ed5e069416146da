"""The training config of :mod:`tandemlift.train.team` (co-training the leader and the
follower with skrl's MAPPO): one frozen dataclass per TOML table, checked as
:mod:`tandemlift.train.config` checks the single-agent configs (same rules, same error messages:
:mod:`tandemlift.train.tables`).

A config file (``train/configs/team/*.toml``) has the tables ``[env]``, ``[ppo]``, ``[mappo]``,
``[reward]``, ``[init]`` and ``[log]``; every key is a field below or in
:mod:`tandemlift.train.hyperparameters` (``[ppo]``: the single-agent trainer's table, mapped onto
skrl by :func:`~tandemlift.train.hyperparameters.skrl_arguments`), with its type, its unit and
its default, which live there and only there. ``[ppo] total_timesteps`` has none and must be
given; a table whose keys all have defaults may be left out. An unknown table, an unknown key, a
missing required key or a value of the wrong type is a ``ValueError`` naming the table and key;
a ``[mappo]`` key that is a ``[ppo]`` one names its ``[ppo]`` spelling.

    cfg = TeamConfig.from_toml("train/configs/team/team.toml")
    cfg.env.env_kwargs()       # the keywords for tandemlift.envs.TeamVectorEnv
    cfg.to_dict()              # plain dict (JSON/TOML shape) for training.json

Team configs live in ``train/configs/team/``, not beside the single-agent ones: every
``train/configs/*.toml`` must be a ``TrainConfig`` (``tests/test_train_config.py``).

Imports neither skrl nor torch: a config is checked before any training library loads.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

from tandemlift.train.config import RewardConfig
from tandemlift.train.hyperparameters import PPOConfig
from tandemlift.train.tables import Document, Table


@dataclass(frozen=True)
class TeamEnvConfig(Table):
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
class MAPPOConfig(Table):
    """``[mappo]``: what the team trainer has beside ``[ppo]``'s hyperparameters: the algorithm,
    the critics, the truncation bootstrap, the critic warm-up and the threads."""

    TABLE: ClassVar[str] = "mappo"
    MOVED: ClassVar[dict[str, str]] = {
        **{
            key: f"[ppo] {key}"
            for key in (
                "total_timesteps",
                "net_arch",
                "activation_fn",
                "log_std_init",
                "learning_rate",
                "gamma",
                "gae_lambda",
                "normalize_obs",
                "clip_obs",
                "seed",
            )
        },
        "rollouts": "[ppo] n_steps",
        "mini_batches": "[ppo] batch_size (samples per minibatch: n_envs * n_steps / mini_batches)",
        "learning_epochs": "[ppo] n_epochs",
        "ratio_clip": "[ppo] clip_range",
        "value_clip": "[ppo] clip_range_vf",
        "value_loss_scale": "[ppo] vf_coef",
        "entropy_loss_scale": "[ppo] ent_coef",
        "grad_norm_clip": "[ppo] max_grad_norm",
        "kl_threshold": "[ppo] target_kl",
        "normalize_value": "[ppo] normalize_reward",
    }

    algorithm: Literal["mappo", "ippo"] = "mappo"
    """``mappo``: each critic sees the ground-truth state (CTDE, ``TeamVectorEnv.state()``);
    ``ippo``: each critic sees only its agent's observation. The actors see only their own."""
    critic_net_arch: tuple[int, ...] = (128, 128)
    """Hidden layer widths of each critic (units); the actors' are ``[ppo] net_arch``."""
    time_limit_bootstrap: bool = True
    """Bootstrap the value at a truncation from the episode's final observation and state."""
    critic_warmup: int = 0
    """Timesteps at the start during which the actors are frozen and only the critics learn
    (for warm-started actors, whose first updates would otherwise follow a fresh critic's
    noise); 0: none."""
    torch_threads: int = 1
    """PyTorch CPU threads (the env batch uses the cores through rayon)."""


@dataclass(frozen=True)
class InitConfig(Table):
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
class TeamLogConfig(Table):
    """``[log]``: what the run writes besides the final policies."""

    TABLE: ClassVar[str] = "log"

    checkpoint_every: int = 0
    """Save skrl's whole agent (both actors, critics, optimizers, normalisers) every this many
    timesteps into ``checkpoints/``; 0: only at the end."""
    curve_window: int = 20
    """Episodes averaged per point of the training curve (the last ones finished)."""


@dataclass(frozen=True)
class TeamConfig(Document):
    """A whole team training config: one field per TOML table."""

    ppo: PPOConfig
    """``[ppo]`` (required: it has ``total_timesteps``)."""
    env: TeamEnvConfig = field(default_factory=TeamEnvConfig)
    mappo: MAPPOConfig = field(default_factory=MAPPOConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    init: InitConfig = field(default_factory=InitConfig)
    log: TeamLogConfig = field(default_factory=TeamLogConfig)

    TABLES: ClassVar[dict[str, type[Table]]] = {
        "env": TeamEnvConfig,
        "ppo": PPOConfig,
        "mappo": MAPPOConfig,
        "reward": RewardConfig,
        "init": InitConfig,
        "log": TeamLogConfig,
    }

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.ppo.total_timesteps <= 0:
            raise ValueError(
                f"[ppo] total_timesteps: must be positive, got {self.ppo.total_timesteps}"
            )
        if self.env.n_envs <= 0:
            raise ValueError(f"[env] n_envs: must be positive, got {self.env.n_envs}")
        self.ppo.mini_batches(self.env.n_envs)  # the minibatches fill a rollout exactly
