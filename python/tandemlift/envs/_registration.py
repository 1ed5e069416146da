"""The registered ids, their registration with Gymnasium, and the SB3 factory."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

#: Registered ids and the UAV each lets the agent fly.
ROLES = {"TandemLift/Leader-v0": "leader", "TandemLift/Follower-v0": "follower"}


def register_envs() -> None:
    """Registers both ids with Gymnasium (idempotent; done on ``import tandemlift``)."""
    for env_id, role in ROLES.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="tandemlift.envs:TandemLiftEnv",
            vector_entry_point="tandemlift.envs:TandemLiftVectorEnv",
            kwargs={"role": role},
        )


def make_sb3_vec_env(env_id: str, n_envs: int = 1, seed: int | None = None, **kwargs: Any):
    """An SB3 ``VecEnv`` (:class:`tandemlift.envs.sb3.TandemLiftSB3VecEnv`) of ``n_envs``
    sub-envs of ``env_id`` (``TandemLift/Leader-v0`` or ``TandemLift/Follower-v0``) on the
    native batch, seeded ``seed + i`` at the first reset, with the env keywords ``kwargs``;
    ``PPO("MlpPolicy", make_sb3_vec_env(...))`` trains on it directly. Imports
    stable-baselines3 (and PyTorch) on its first call."""
    if env_id not in ROLES:
        raise ValueError(f"unknown env id {env_id!r} (known: {', '.join(ROLES)})")
    try:
        from tandemlift.envs.sb3 import TandemLiftSB3VecEnv
    except ImportError as e:  # pragma: no cover - SB3 is optional
        if e.name is None or not e.name.startswith(("stable_baselines3", "torch")):
            raise
        raise ImportError(
            "make_sb3_vec_env needs stable-baselines3 (pip install stable-baselines3)"
        ) from e
    return TandemLiftSB3VecEnv(ROLES[env_id], n_envs, seed=seed, **kwargs)
