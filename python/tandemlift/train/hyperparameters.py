"""``[ppo]``: the PPO hyperparameters of every trainer, in one vocabulary (SB3's names).

One dataclass, :class:`PPOConfig`, is the ``[ppo]`` table of the single-agent configs
(:mod:`tandemlift.train.config`, :mod:`tandemlift.train.clone_config`) and of the team configs
(:mod:`tandemlift.train.team_config`). :func:`sb3_arguments` maps it onto Stable-Baselines3's
``PPO`` (:mod:`tandemlift.train.ppo`), :func:`skrl_arguments` onto skrl's ``MAPPO``/``IPPO``
configuration (:mod:`tandemlift.train.team_agent`); those two functions are the only places
the names of either library's arguments are written.

Imports neither SB3, skrl nor torch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

from tandemlift.train.tables import Table


@dataclass(frozen=True)
class PPOConfig(Table):
    """``[ppo]``: the policy network, PPO's hyperparameters, the budget and the seed."""

    TABLE: ClassVar[str] = "ppo"

    total_timesteps: int
    """Training budget: agent steps (single agent) or team steps (team), summed over the
    sub-environments (required)."""
    policy: str = "MlpPolicy"
    """SB3 policy class name (the team's actors are shaped as ``MlpPolicy``'s, the only one it
    takes)."""
    net_arch: tuple[int, ...] = (64, 64)
    """Hidden layer widths of the policy MLP (SB3: and of its value MLP; units per layer)."""
    activation_fn: Literal["tanh", "relu"] = "tanh"
    """Activation of the hidden layers (``torch.nn.Tanh``, SB3's default, or ``torch.nn.ReLU``);
    ``tandemlift evaluate`` rebuilds the network with it."""
    log_std_init: float = 0.0
    """Initial log standard deviation of the Gaussian actions (natural log, action units)."""
    learning_rate: float = 3e-4
    """Adam step size (constant)."""
    n_steps: int = 256
    """Rollout length per sub-environment and update (agent steps; skrl's ``rollouts``)."""
    batch_size: int = 512
    """Minibatch size (samples); skrl's ``mini_batches`` is ``n_envs * n_steps / batch_size``,
    which must be a whole number."""
    n_epochs: int = 5
    """Passes over each rollout buffer per update (count; skrl's ``learning_epochs``)."""
    gamma: float = 0.99
    """Discount factor per agent step (also SB3's reward normaliser's)."""
    gae_lambda: float = 0.95
    """GAE bias/variance trade-off (lambda)."""
    clip_range: float = 0.2
    """PPO's clipping of the probability ratio (fraction; skrl's ``ratio_clip``)."""
    clip_range_vf: float | None = None
    """Clipping of the value prediction's change per update; ``None``: none (skrl's
    ``value_clip``, 0 for none). SB3 clips in reward units, skrl in the units of its value
    normaliser when ``normalize_reward`` is on."""
    ent_coef: float = 0.0
    """Entropy bonus coefficient in the loss (skrl's ``entropy_loss_scale``)."""
    vf_coef: float = 0.5
    """Weight of the value loss (skrl's ``value_loss_scale``)."""
    max_grad_norm: float = 0.5
    """Global gradient-norm clip (skrl's ``grad_norm_clip``)."""
    target_kl: float | None = None
    """Stop an update's epochs early beyond this approximate KL; ``None``: never (skrl's
    ``kl_threshold``, 0 for never)."""
    normalize_obs: bool = True
    """Normalise observations with running statistics, saved with the policy (SB3's
    ``VecNormalize``; skrl's observation preprocessor with ``VecNormalize``'s arithmetic)."""
    clip_obs: float = 10.0
    """Clip normalised observations to +- this."""
    normalize_reward: bool = True
    """Keep the critic's targets near unit scale: SB3 divides the rewards by the running
    standard deviation of the discounted return (``VecNormalize``); skrl standardises the value
    targets with running statistics (its value preprocessor)."""
    seed: int = 0
    """Seed of the networks' initialisation, of the sampling and of the env batch (sub-env i
    starts from seed + i)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.total_timesteps < 0:
            raise ValueError(f"[ppo] total_timesteps: must be >= 0, got {self.total_timesteps}")
        for key in ("n_steps", "batch_size", "n_epochs"):
            if getattr(self, key) <= 0:
                raise ValueError(f"[ppo] {key}: must be positive, got {getattr(self, key)}")
        for key in ("clip_range_vf", "target_kl", "clip_obs", "max_grad_norm"):
            value = getattr(self, key)
            if value is not None and not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"[ppo] {key}: must be positive and finite, got {value}")

    def mini_batches(self, n_envs: int) -> int:
        """skrl's minibatch count for a rollout of ``n_envs`` sub-environments."""
        samples = n_envs * self.n_steps
        if self.batch_size > samples or samples % self.batch_size:
            raise ValueError(
                f"[ppo] batch_size: {self.batch_size} does not divide a rollout of "
                f"n_envs * n_steps = {samples} samples"
            )
        return samples // self.batch_size


def sb3_arguments(ppo: PPOConfig) -> dict[str, Any]:
    """Keywords of ``stable_baselines3.PPO`` (beside the policy and the env) for ``ppo``; the
    activation is the name of its ``torch.nn`` class (the caller looks it up)."""
    return {
        "learning_rate": ppo.learning_rate,
        "n_steps": ppo.n_steps,
        "batch_size": ppo.batch_size,
        "n_epochs": ppo.n_epochs,
        "gamma": ppo.gamma,
        "gae_lambda": ppo.gae_lambda,
        "clip_range": ppo.clip_range,
        "clip_range_vf": ppo.clip_range_vf,
        "ent_coef": ppo.ent_coef,
        "vf_coef": ppo.vf_coef,
        "max_grad_norm": ppo.max_grad_norm,
        "target_kl": ppo.target_kl,
        "seed": ppo.seed,
    }


def skrl_arguments(ppo: PPOConfig, n_envs: int) -> dict[str, Any]:
    """Fields of skrl's ``MAPPO_CFG`` / ``IPPO_CFG`` for ``ppo`` on ``n_envs`` sub-environments
    (the preprocessors, which need the spaces, are the caller's)."""
    if ppo.policy != "MlpPolicy":
        raise ValueError(
            f"[ppo] policy: the team trainer builds MlpPolicy actors, got {ppo.policy}"
        )
    return {
        "rollouts": ppo.n_steps,
        "learning_epochs": ppo.n_epochs,
        "mini_batches": ppo.mini_batches(n_envs),
        "discount_factor": ppo.gamma,
        "gae_lambda": ppo.gae_lambda,
        "learning_rate": ppo.learning_rate,
        "grad_norm_clip": ppo.max_grad_norm,
        "ratio_clip": ppo.clip_range,
        "value_clip": ppo.clip_range_vf or 0.0,
        "entropy_loss_scale": ppo.ent_coef,
        "value_loss_scale": ppo.vf_coef,
        "kl_threshold": ppo.target_kl or 0.0,
    }
