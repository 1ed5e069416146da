"""The single Gymnasium environment: one TandemLift episode (a one-env native batch)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from tandemlift._seeds import check_seed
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
class TandemLiftEnv(FromArguments, NativeHandle, gym.Env):
    """One TandemLift episode: the agent flies the leader or the follower UAV.

    ## Description
    Two quadrotors, a leader and a follower, carry a rigid bar on two cables and never talk to
    each other: the leader steers the bar so that its end c2 tracks a reference; the follower,
    which knows neither the reference nor the leader's state, reacts to what its own sensors
    feel (the paper's triggered switching and impedance control). The agent flies one UAV
    (`role`), the paper's baseline the other. Registered on `import tandemlift` as
    `TandemLift/Leader-v0` (`role='leader'`) and `TandemLift/Follower-v0` (`role='follower'`);
    `gym.make(id, **keywords)` builds one. The physics, sensors, estimators and controllers run
    in Rust: the env is a one-env batch of the native core (`core`, a `_core.NativeVecEnv`).

    `reset` and `step` return an `info` dict with the same keys every time, numbers only (so any
    library can stack it into tensors): every scalar of the core's info table as a float (see
    Rewards), `end_reason` as an int (0 while the episode runs, else why it ended: see Episode
    End) and `baseline_action` (2,) ((4,) below `action_level='payload_force'`, with
    `action_low` and `action_high`, the actions' physical ranges). `end_message` holds the
    core's text of why the episode ended in the last step (None otherwise). Stepping after
    `terminated` or `truncated` without `reset()` raises `TandemLiftError`; after `close()`
    every call raises `RuntimeError`. The env pickles (`pickle`, cloudpickle) as its
    constructor's arguments: the copy is a fresh env that must be reset, no episode state
    travels. `metrics()` and `trace()` give the episode's metrics and trace (with
    `record_trace=True`), `episode_info()` its seed and drawn parameters. Bad input (keywords,
    seeds, actions) raises the exceptions listed in `docs/ROBUSTNESS.md`.

    ## Action Space
    {action_space}

    ## Observation Space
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

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    @_keywords.with_keywords(
        "single",
        *_keywords.leading(("role", "leader"), ("render_mode", None), ("render_view", "top")),
    )
    def __init__(
        self,
        role: str = "leader",
        render_mode: str | None = None,
        render_view: str = "top",
        **keywords: Any,
    ):
        keywords = _keywords.collect(keywords)
        self._arguments = {"role": role, "render_mode": render_mode, **keywords}
        check_render_mode(render_mode)
        check_render_view(render_view)
        self._batch: Batch | None = Batch(1, role, "disabled", keywords, single=True)
        self.role = role
        self.render_mode = render_mode
        self.observation_space = self._batch.observation_space()
        self.action_space = self._batch.action_space()
        self.metadata = {**self.metadata, "render_fps": self._batch.render_fps()}
        self._obs_names = _keywords.observation_names(self._batch.spec["agents"][0])
        self._renderer = Renderer(render_view)

    @property
    def obs_names(self) -> tuple[str, ...]:
        """The name of every observation component, in order (the agent spec's)."""
        return self._obs_names

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        b = self._open("reset()")
        check_options(options, ())
        s = None if seed is None else check_seed(seed)
        b.reset([s])
        super().reset(seed=s)
        if self.render_mode is not None:
            self._renderer.restart(b.core, 0)
        return b.obs[0].copy(), b.info_row(0)

    def step(self, action: Any):
        b = self._open("step()")
        b.step(action)
        info = b.info_row(0)
        if self.render_mode is not None:
            self._renderer.record(self.core, 0)
        return (
            b.obs[0].copy(),
            float(b.rewards[0]),
            bool(b.terminated[0]),
            bool(b.truncated[0]),
            info,
        )

    @property
    def end_message(self) -> str | None:
        """The Rust core's message of why the episode ended in the last step (``"time limit"``,
        ``"crash: a body reached the ground at t = 3.10 s"``, ...), None if it did not end
        there; ``info["end_reason"]`` is its code."""
        return self._open("end_message").end_messages().get(0)

    def render(self) -> np.ndarray | None:
        self._open("render()")
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode='rgb_array'")
            return None
        return self._renderer.frame(self.core, 0)

    def schedule_leader_reference(self, waypoints, segment_times, at: float | None = None):
        """From time ``at`` (default: now) the leader follows a minimum-snap reference from its
        current reference point through ``waypoints``, continuing the current reference's
        velocity, acceleration and jerk; the follower is not told."""
        self.core.schedule_leader_reference(
            0, [tuple(map(float, w)) for w in waypoints], [float(t) for t in segment_times], at
        )
        if self.render_mode is not None:
            self._renderer.path = self.core.reference_path(0, 400)

    def metrics(self) -> dict[str, Any]:
        """The episode's metrics as ``_core.BaselineRun.metrics`` (needs ``record_trace``)."""
        return self.core.metrics(0)

    def trace(self) -> dict[str, np.ndarray]:
        """The episode's trace (needs ``record_trace``)."""
        return self.core.trace(0)

    def episode_info(self) -> dict[str, Any]:
        """Seed, scenario and the drawn payload parameters of the episode."""
        return self.core.episode_info(0)

    def close(self) -> None:
        """Frees the Rust env; every later call but ``close`` raises ``RuntimeError``."""
        self._batch = None
        super().close()
