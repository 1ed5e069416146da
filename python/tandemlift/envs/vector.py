"""The Gymnasium vector environment: a batch of TandemLift episodes stepped natively in Rust."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from tandemlift._core import TandemLiftError
from tandemlift._seeds import seed_list
from tandemlift.envs import _docs, _keywords
from tandemlift.envs._batch import (
    Batch,
    FromArguments,
    NativeHandle,
    Renderer,
    check_options,
    check_render_mode,
    check_render_view,
)


@_docs.document
class TandemLiftVectorEnv(FromArguments, NativeHandle, VectorEnv):
    """A batch of TandemLift episodes stepped natively in Rust.

    ## Description
    `num_envs` sub-envs of `TandemLift/Leader-v0` or `TandemLift/Follower-v0` (see
    `TandemLiftEnv` for the task) in one native batch: a batch step is one call into Rust (GIL
    released, sub-envs spread over cores with rayon, results written into preallocated numpy
    arrays). `gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point", **keywords)`
    builds one.

    Autoreset: Gymnasium 1.x's default `AutoresetMode.NEXT_STEP`. The step in which a sub-env
    terminates or truncates returns that episode's last observation; the *next* step ignores
    that sub-env's action, resets it (with the next seed of its own stream) and returns the new
    episode's first observation with reward 0 and terminated = truncated = False.

    Seeding: every seed is a u64, an int in [0, 2**64). `reset(seed=s)` seeds sub-env `i` with
    `s + i` (so `s + num_envs - 1` must be below 2**64), a list (one int or None per sub-env)
    gives each its own; sub-env `i` equals `gym.make(id).reset(seed=s + i)` bit for bit,
    whatever the number of threads (`RAYON_NUM_THREADS`). Gymnasium's `np_random` is seeded with
    sub-env 0's seed. `reset(options={"reset_mask": mask})` resets only the sub-envs whose entry
    is true; `options` takes no other key. `step()` before every sub-env has been reset raises
    `TandemLiftError`; after `close()` every call raises `RuntimeError`.

    `infos` has the same keys at every reset and step, numbers only: every scalar of the core's
    info table (the time, the ground-truth errors and the reward terms, see Rewards) as (N,)
    float64 arrays, `end_reason` as (N,) int64 (0 while a sub-env's episode runs, else why it
    ended: see Episode End) and `baseline_action` as (N, d) (d = 2 at `payload_force`, 4
    below, where `baseline_command`, the stack's own command in physical units, `action_low`
    and `action_high` join it); each key `k` has its mask `_k`
    (all true). `end_messages` maps the sub-envs whose episode ended in the last step to the
    core's text of why. The env pickles as its constructor's arguments (a fresh batch that must
    be reset; no episode state travels).

    ## Action Space
    A sub-env's, as below; the batch's (`action_space`) stacks N of them, shape (N, d).

    {action_space}

    ## Observation Space
    A sub-env's (`single_observation_space`), as below; the batch's stacks N of them.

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

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 20,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    @_keywords.with_keywords(
        "single",
        *_keywords.leading(
            ("num_envs", 1),
            ("role", "leader"),
            ("render_mode", None),
            ("render_view", "top"),
            ("worlds", "shared"),
        ),
    )
    def __init__(
        self,
        num_envs: int = 1,
        role: str = "leader",
        render_mode: str | None = None,
        render_view: str = "top",
        worlds: str = "shared",
        **keywords: Any,
    ):
        keywords = _keywords.collect(keywords)
        self._arguments = {
            "num_envs": num_envs,
            "role": role,
            "render_mode": render_mode,
            "worlds": worlds,
            **keywords,
        }
        check_render_mode(render_mode)
        check_render_view(render_view)
        self._batch: Batch | None = Batch(
            num_envs, role, "next_step", keywords, single=False, worlds=worlds
        )
        n = self._batch.n
        self.role = role
        self.render_mode = render_mode
        self.num_envs = n
        self.single_observation_space = self._batch.observation_space()
        self.single_action_space = self._batch.action_space()
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self.metadata = {**self.metadata, "render_fps": self._batch.render_fps()}
        self._obs_names = _keywords.observation_names(self._batch.spec["agents"][0])
        self._all = np.ones(n, np.bool_)
        self._renderers = [Renderer(render_view) for _ in range(n)]
        self._needs_restart = np.zeros(n, np.bool_)
        # Which sub-envs have been reset at least once: step() needs all of them.
        self._started = np.zeros(n, np.bool_)

    @property
    def obs_names(self) -> tuple[str, ...]:
        """The name of every component of a sub-env's observation, in order."""
        return self._obs_names

    def _infos(self) -> dict[str, Any]:
        b = self._open("infos")
        infos: dict[str, Any] = {}
        for k, v in b.info_columns().items():
            infos[k] = v
            # Gymnasium's mask key: every sub-env has every key.
            infos["_" + k] = self._all
        return infos

    @property
    def end_messages(self) -> dict[int, str]:
        """The Rust core's message of why each episode that ended in the last step ended, by
        sub-env index (``infos["end_reason"]`` holds the codes)."""
        return self._open("end_messages").end_messages()

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        b = self._open("reset()")
        mask = check_options(options, ("reset_mask",)).get("reset_mask")
        if mask is not None:
            try:
                mask = np.asarray(mask, dtype=np.bool_)
            except (TypeError, ValueError) as exc:
                raise TypeError(f"options['reset_mask'] must be a bool array: {exc}") from None
            if mask.shape != (self.num_envs,):
                raise ValueError(
                    f"options['reset_mask'] must have shape ({self.num_envs},), got {mask.shape}"
                )
        seeds = seed_list(seed, self.num_envs)
        b.reset(seeds, mask)
        # Gymnasium's own generator (self.np_random): seeded with sub-env 0's seed, if it has one.
        super().reset(seed=seeds[0] if mask is None or mask[0] else None)
        self._started |= True if mask is None else mask
        if self.render_mode is not None:
            for i in range(self.num_envs):
                if mask is None or mask[i]:
                    self._renderers[i].restart(b.core, i)
        return b.obs.copy(), self._infos()

    def step(self, actions: Any):
        b = self._open("step()")
        if not self._started.all():
            never = np.flatnonzero(~self._started).tolist()
            raise TandemLiftError(
                f"step() before reset(): sub-env(s) {never} have never been reset; call reset() "
                "first"
            )
        b.step(actions)
        if self.render_mode is not None:
            for i in range(self.num_envs):
                if self._needs_restart[i]:
                    self._renderers[i].restart(b.core, i)
                else:
                    self._renderers[i].record(b.core, i)
            self._needs_restart = b.terminated | b.truncated
        return (
            b.obs.copy(),
            b.rewards.copy(),
            b.terminated.copy(),
            b.truncated.copy(),
            self._infos(),
        )

    def render(self) -> tuple[np.ndarray, ...] | None:
        self._open("render()")
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode='rgb_array'")
            return None
        return tuple(r.frame(self.core, i) for i, r in enumerate(self._renderers))

    def schedule_leader_reference(self, index: int, waypoints, segment_times, at=None) -> None:
        """Sub-env ``index``'s leader switches to a new reference (see TandemLiftEnv's)."""
        self.core.schedule_leader_reference(
            int(index),
            [tuple(map(float, w)) for w in waypoints],
            [float(t) for t in segment_times],
            at,
        )

    def close_extras(self, **kwargs: Any) -> None:
        self._batch = None  # frees the Rust envs; further calls raise
