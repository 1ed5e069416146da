"""The trained actors of :mod:`tandemlift.train.team` as single-agent policy folders, and their
check.

Each role's folder is one that ``tandemlift evaluate`` loads as it loads a single-agent one,
without unpickling anything (:mod:`tandemlift.policy_files`, :mod:`tandemlift.seats`):
``policy.pth`` holds the actor's weights in the layout of SB3's ``MlpPolicy`` (the per-agent
value head of that layout is zero, since the critic that trained the actor is centralised and
lives in the checkpoint), ``normalization.json`` the actor's observation statistics and
``training.json`` the run's record with the role's view of the team config in the single-agent
schema (``config``, from which the loader rebuilds the network). :func:`check_saved` loads each
folder as ``tandemlift evaluate`` does and requires it to act bit for bit as the trained actor.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

from tandemlift import policy_files
from tandemlift.roles import ENV_IDS, ROLES
from tandemlift.train.team_agent import Actor, ObsNormalizer, actor_keys
from tandemlift.train.team_config import TeamConfig, action_level, action_mode


def sb3_state_dict(actor: Actor, template: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """``template`` (the state_dict of the SB3 network the loader rebuilds) filled with the
    actor's weights; its value-function keys, which acting never reads, are zero."""
    own = {sb3: v for k, v in actor.state_dict().items() for sb3 in [actor_keys(actor)[k]]}
    out = {}
    for key, want in template.items():
        v = own.get(key, torch.zeros_like(want))
        if tuple(v.shape) != tuple(want.shape):  # pragma: no cover - the same construction
            raise RuntimeError(f"{key}: the actor has {tuple(v.shape)}, SB3 {tuple(want.shape)}")
        out[key] = v.detach().cpu().clone().to(want.dtype)
    return out


def role_config(cfg: TeamConfig, role: str) -> dict[str, Any]:
    """The role's view of the team config in :mod:`tandemlift.train.config`'s schema (what
    :func:`tandemlift.policy_files.load_trained` rebuilds the actor and its env settings from):
    the role's ``[env]``, the team's ``[ppo]`` (one vocabulary for both trainers) and ``[log]``."""
    e = cfg.env
    channel = {"message_size": e.message_size} if e.message_size else {}
    tables = cfg.to_dict()
    return {
        "env": {
            **channel,
            "id": ENV_IDS[role],
            "n_envs": e.n_envs,
            "scenario": e.scenario,
            "action_mode": action_mode(e, role),
            "action_level": action_level(e, role),
            "action_repeat": e.action_repeat,
            "max_episode_seconds": e.max_episode_seconds,
            "team_reward": e.team_reward if role == "follower" else False,
            "privileged": False,
        },
        "ppo": tables["ppo"],
        "log": {"checkpoint_every": cfg.log.checkpoint_every},
    }


def normalization(pre: Any, obs_size: int, gamma: float, clip_obs: float) -> dict[str, Any]:
    """``normalization.json`` (the format of :func:`tandemlift.policy_files.normalization_record`)
    of an actor's observation normaliser (none: identity)."""
    if not isinstance(pre, ObsNormalizer):
        rec = policy_files.normalization_record(None, obs_size)
        return {**rec, "gamma": gamma}

    def floats(t: torch.Tensor) -> list[float]:
        return [float(x) for x in t.detach().cpu().double().numpy()]

    return {
        "format": policy_files.NORMALIZATION_FORMAT,
        "norm_obs": True,
        "norm_reward": False,
        "clip_obs": float(pre.clip_threshold),
        "clip_reward": clip_obs,
        "gamma": gamma,
        "epsilon": float(pre.epsilon),
        "obs_rms": {
            "mean": floats(pre.running_mean),
            "var": floats(pre.running_variance),
            "count": float(pre.current_count),
        },
        "ret_rms": {"mean": 0.0, "var": 1.0, "count": 0.0},
    }


def save_actor(agent, cfg: TeamConfig, role: str, folder: Path, record: dict) -> None:
    """Writes ``folder/{training.json, policy.pth, normalization.json}`` for ``role``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / policy_files.TRAINING_FILE).write_text(
        json.dumps({**record, "role": role, "config": role_config(cfg, role)}, indent=2) + "\n"
    )
    template, _ = policy_files.network_from_training(folder, role)
    state = sb3_state_dict(agent.policies[role], template.state_dict())
    torch.save(state, folder / policy_files.WEIGHTS_FILE)
    pre = agent._observation_preprocessor[role]
    size = agent.observation_spaces[role].shape[0]
    norm = normalization(pre, size, cfg.ppo.gamma, cfg.ppo.clip_obs)
    (folder / policy_files.NORMALIZATION_FILE).write_text(
        json.dumps(norm, indent=2, allow_nan=False) + "\n"
    )


def trained_action(agent, role: str, obs: np.ndarray) -> np.ndarray:
    """The trained actor's deterministic action (the Gaussian's mean, clipped) for one raw
    observation, through the agent's own preprocessor."""
    with torch.no_grad():
        x = agent._observation_preprocessor[role](torch.as_tensor(obs[None], dtype=torch.float32))
        _, out = agent.policies[role].act({"observations": x}, role="policy")
    return np.clip(out["mean_actions"][0].numpy(), -1.0, 1.0).astype(np.float32)


def check_saved(agent, out: Path, observations: dict[str, np.ndarray]) -> None:
    """Each actor as ``tandemlift evaluate`` loads it from ``out/<role>`` (no pickle) acts bit
    for bit as the trained one: on observations of the run and random ones around the
    statistics (some far out, clipped)."""
    rng = np.random.default_rng(0)
    for role in ROLES:
        act = policy_files.load_trained(out / role, role).make_act(None)
        raw = [np.asarray(observations[role], np.float32)]
        norm = json.loads((out / role / policy_files.NORMALIZATION_FILE).read_text())["obs_rms"]
        mean, var = np.asarray(norm["mean"]), np.asarray(norm["var"])
        spread = np.sqrt(var + 1e-8) * rng.choice([1.0, 30.0], (64, 1))
        raw.append((mean + spread * rng.normal(size=(64, mean.size))).astype(np.float32))
        for x in np.concatenate(raw):
            want, got = trained_action(agent, role, x), act(x)
            if got.tobytes() != want.tobytes():
                raise RuntimeError(f"{out / role}: the saved actor acts {got}, trained {want}")
