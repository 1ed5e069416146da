"""The Stable-Baselines3 ``VecEnv`` on the native batch.

This module imports stable-baselines3 (and so PyTorch); :mod:`tandemlift.envs` does not import
it, :func:`tandemlift.envs.make_sb3_vec_env` does, on its first call.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

from tandemlift._core import TandemLiftError
from tandemlift._seeds import seed_list
from tandemlift.envs import _docs, _keywords
from tandemlift.envs._batch import (
    END_REASON,
    Batch,
    FromArguments,
    NativeHandle,
    Renderer,
    check_render_mode,
)


@_docs.document
class TandemLiftSB3VecEnv(FromArguments, NativeHandle, VecEnv):
    """An SB3 ``VecEnv`` of TandemLift episodes on the native batch.

    ## Description
    `n_envs` sub-envs of `TandemLift/Leader-v0` or `TandemLift/Follower-v0` (see
    `TandemLiftEnv` for the task) in one native batch, stepped in one call into Rust.
    `tandemlift.envs.make_sb3_vec_env(id, n_envs, seed, **keywords)` builds one;
    `PPO("MlpPolicy", env)` trains on it directly. Wrap it in `VecMonitor` for episode
    statistics.

    SB3's convention: an ending sub-env is reset in the same step (in Rust);
    `infos[i]["terminal_observation"]` holds its last observation and
    `infos[i]["TimeLimit.truncated"]` says whether it was truncated; `infos[i]` also holds the
    episode's `end_reason` (an int code, see Episode End), `x_e` and `y_e`, numbers only. The
    infos of the other sub-envs are empty. `end_messages` maps the sub-envs whose episode ended
    in the last step to the core's text of why. The env pickles as its constructor's arguments
    (a fresh batch that must be reset; no episode state travels). Rewards are
    float32. `seed(s)` (or `seed=` here) seeds sub-env `i` with `s + i` at the next reset (seeds
    are u64: `s + n_envs - 1` must be below 2**64). `step` before `reset` raises
    `TandemLiftError`; after `close()` every call raises `RuntimeError`.

    ## Action Space
    A sub-env's, as below.

    {action_space}

    ## Observation Space
    A sub-env's, as below.

    {observation_space}

    ## Rewards
    {rewards}

    ## Starting State
    {starting_state}

    ## Episode End
    {episode_end}

    ## Arguments
    {arguments}

    ## Version History
    {version_history}
    """

    @_keywords.with_keywords(
        "single",
        *_keywords.leading(
            ("role", _keywords.REQUIRED),
            ("n_envs", _keywords.REQUIRED),
            ("seed", None),
            ("render_mode", None),
        ),
    )
    def __init__(
        self,
        role: str,
        n_envs: int,
        seed: int | None = None,
        render_mode: str | None = None,
        **keywords: Any,
    ):
        keywords = _keywords.collect(keywords)
        self._arguments = {
            "role": role,
            "n_envs": n_envs,
            "seed": seed,
            "render_mode": render_mode,
            **keywords,
        }
        check_render_mode(render_mode)
        try:
            self._batch: Batch | None = Batch(n_envs, role, "same_step", keywords, single=False)
        except (TypeError, ValueError) as exc:
            # Rust names the count `num_envs`, SB3's name for it is n_envs.
            if "num_envs" not in str(exc):
                raise
            raise type(exc)(str(exc).replace("num_envs", "n_envs")) from None
        n = self._batch.n
        self._started = False
        self.role = role
        self.render_mode = render_mode
        obs_space = self._batch.observation_space()
        self._obs_names = _keywords.observation_names(self._batch.spec["agents"][0])
        self._renderers = [Renderer() for _ in range(n)]
        super().__init__(n, obs_space, self._batch.action_space())
        self._actions: Any = None
        if seed is not None:
            self.seed(seed)

    @property
    def obs_names(self) -> tuple[str, ...]:
        """The name of every component of a sub-env's observation, in order."""
        return self._obs_names

    def seed(self, seed: int | None = None) -> list[int | None]:
        """Sub-env ``i`` gets ``seed + i`` at the next reset (``seed + n_envs - 1`` must be below
        2**64: seeds are u64); None draws a random one, as SB3 does."""
        if seed is None:
            return list(super().seed(None))
        self._seeds = seed_list(seed, self.num_envs)
        return self._seeds

    def reset(self):
        b = self._open("reset()")
        b.reset(list(self._seeds))
        self._started = True
        self._reset_seeds()
        self._reset_options()
        if self.render_mode is not None:
            for i, r in enumerate(self._renderers):
                r.restart(b.core, i)
        return b.obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        self._open("step()")
        self._actions = actions

    def step_wait(self):
        b = self._open("step()")
        if not self._started:
            raise TandemLiftError("step() before reset(): call reset() first")
        b.step(self._actions)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i, _ in b.ended:
            infos[i]["terminal_observation"] = b.final_obs[i].copy()
            infos[i]["TimeLimit.truncated"] = bool(b.truncated[i] and not b.terminated[i])
            infos[i][END_REASON] = int(b.info_value(i, END_REASON))
            infos[i]["x_e"] = b.info_value(i, "x_e")
            infos[i]["y_e"] = b.info_value(i, "y_e")
        if self.render_mode is not None:
            for i, r in enumerate(self._renderers):
                if b.autoreset[i]:
                    r.restart(b.core, i)
                else:
                    r.record(b.core, i)
        return (
            b.obs.copy(),
            b.rewards.astype(np.float32),
            b.terminated | b.truncated,
            infos,
        )

    @property
    def end_messages(self) -> dict[int, str]:
        """The Rust core's message of why each episode that ended in the last step ended, by
        sub-env index."""
        return self._open("end_messages").end_messages()

    def close(self) -> None:
        """Frees the Rust envs; every later call but ``close`` raises ``RuntimeError``."""
        self._batch = None

    def get_images(self):
        b = self._open("get_images()")
        return [r.frame(b.core, i) for i, r in enumerate(self._renderers)]

    def _indices(self, indices) -> list[int]:
        return list(self._get_indices(indices))

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        core = self._open("env_method()").core
        return [getattr(core, method_name)(i, *args, **kwargs) for i in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]
