"""skrl's multi-agent env over TandemLift's native team batch (for :mod:`tandemlift.train.team`).

:class:`TeamSkrlEnv` wraps a :class:`tandemlift.envs.TeamVectorEnv` (same-step autoreset) for
skrl's MAPPO and IPPO: each agent gets its own observation and the ground-truth state of
``TeamVectorEnv.state()`` (what a centralised critic reads), the rewards are the env's (the core
adds the config's ``[reward]`` terms, as env keywords), and each ended episode's final
observations and state come with the step, so the trainer can bootstrap a truncated episode from
its own end.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
import torch
from skrl.envs.wrappers.torch.base import MultiAgentEnvWrapper

from tandemlift.envs import TeamVectorEnv
from tandemlift.roles import ROLES
from tandemlift.train.team_config import TeamConfig


class TeamSkrlEnv(MultiAgentEnvWrapper):
    """skrl's multi-agent interface over a :class:`tandemlift.envs.TeamVectorEnv` (same-step
    autoreset): torch tensors in and out, per-agent ``(N, 1)`` rewards and episode flags, the
    ground-truth state for every agent, the env's reward, and each ended episode's
    final observations and state in ``infos["final_observations"]`` / ``["final_states"]``
    (``infos["final_mask"]``). Actions are float32 as sampled; the env clips them to [-1, 1]."""

    def __init__(self, cfg: TeamConfig) -> None:
        env = TeamVectorEnv(cfg.env.n_envs, autoreset_mode="same_step", **cfg.env_kwargs())
        super().__init__(env)
        self._device = torch.device("cpu")
        self.cfg = cfg
        self.seed = cfg.ppo.seed
        self._state = None

    # spaces: the env's own dicts
    @property
    def possible_agents(self) -> list[str]:
        return list(ROLES)

    @property
    def agents(self) -> list[str]:
        return list(ROLES)

    @property
    def num_envs(self) -> int:
        return self._env.num_envs

    @property
    def observation_spaces(self) -> dict[str, gymnasium.Space]:
        return {a: self._env.observation_spaces[a] for a in ROLES}

    @property
    def action_spaces(self) -> dict[str, gymnasium.Space]:
        return {a: self._env.action_spaces[a] for a in ROLES}

    @property
    def state_spaces(self) -> dict[str, gymnasium.Space]:
        return {a: self._env.state_space for a in ROLES}

    @staticmethod
    def _t(x: Any) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x, np.float32))

    def reset(self) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
        obs, infos = self._env.reset(seed=self.seed)
        self._state = self._t(self._env.state())
        return {a: self._t(obs[a]) for a in ROLES}, infos

    def state(self) -> dict[str, torch.Tensor]:
        return {a: self._state for a in ROLES}

    def task_rewards(self, rewards: dict[str, np.ndarray], infos: dict[str, Any]) -> dict:
        """Each agent's reward without the ``[reward]`` shaping terms (the core's ``info``
        columns of the terms that are on): the task's own return, which the trainer logs beside
        the one it optimises."""
        shaping = np.zeros(self.num_envs)
        for key in self._env.shaping_keys:
            shaping = shaping + np.asarray(infos[key], np.float64)
        return {a: np.asarray(r, np.float64) - shaping for a, r in rewards.items()}

    def step(self, actions: dict[str, torch.Tensor]):
        acts = {a: actions[a].detach().cpu().numpy().astype(np.float32) for a in ROLES}
        obs, rewards, terminated, truncated, infos = self._env.step(acts)
        state = np.asarray(self._env.state(), np.float32)
        mask = np.asarray(infos["_final"], bool)
        final_obs, final_state = obs, state
        if mask.any():
            final_obs = {a: np.array(obs[a], np.float32) for a in ROLES}
            for a in ROLES:
                final_obs[a][mask] = infos["final_obs"][a][mask]
            final_state = state.copy()
            if "final_state" in infos:
                final_state[mask] = np.asarray(infos["final_state"], np.float32)[mask]
            else:  # the env reports no final state: the state before the last step
                final_state[mask] = self._state.numpy()[mask]
        self._state = self._t(state)
        n = self.num_envs
        term = torch.as_tensor(np.asarray(terminated, bool)).view(n, 1)
        trunc = torch.as_tensor(np.asarray(truncated, bool)).view(n, 1)
        infos = dict(infos)
        infos["final_mask"] = mask
        infos["final_observations"] = {a: self._t(final_obs[a]) for a in ROLES}
        infos["final_states"] = {a: self._t(final_state) for a in ROLES}
        infos["env_rewards"] = self.task_rewards(rewards, infos)
        return (
            {a: self._t(obs[a]) for a in ROLES},
            {a: torch.as_tensor(rewards[a], dtype=torch.float32).view(n, 1) for a in ROLES},
            {a: term for a in ROLES},
            {a: trunc for a in ROLES},
            infos,
        )

    def render(self, *args, **kwargs) -> Any:
        return None

    def close(self) -> None:
        self._env.close()
