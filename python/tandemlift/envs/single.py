"""Gymnasium and Stable-Baselines3 environments on TandemLift's native, vectorised Rust core.

Two ids are registered on ``import tandemlift``:

* ``TandemLift/Leader-v0``: the agent flies the leader; the follower runs the paper's baseline.
* ``TandemLift/Follower-v0``: the agent flies the follower; the leader runs the baseline.

``gym.make(id, **kw)`` gives a :class:`TandemLiftEnv`; ``gym.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point", **kw)`` gives a :class:`TandemLiftVectorEnv` whose batch
step is one call into Rust (GIL released, sub-envs spread over cores with rayon, results written
into preallocated numpy arrays); :func:`make_sb3_vec_env` gives an SB3 ``VecEnv`` over the same
batch.

Keyword arguments (all three)
-----------------------------
``scenario``            ``"figure8"`` (default), ``"switch"``, ``"noise1"``..``"noise3"``, ``"S"``,
                        ``"U"`` (the paper's, for evaluation), ``"obstacles"``, ``"popup"``
                        (hybrid A* around obstacles; a collision terminates) or ``"random"``
                        (training: 3-6 random
                        waypoints in a 10 m box through minimum snap at a random peak speed of
                        0.3-0.8 m/s, a random row of the paper's disturbance table or none,
                        payload mass 0.4-0.6 kg and each cable 0.15-0.22 m, all from the reset's
                        seed).
``disturbance``         ``None`` (the scenario's own), ``"none"``, ``"noise1"``..``"noise3"`` or a
                        path to a TOML scenario file whose ``[disturbance]`` table is used.
``scenario_file``       a TOML scenario file replacing plant, sensors and disturbance.
``action_mode``         ``"replace"`` (default) or ``"residual"``.
``action_repeat``       outer periods (10 ms each) per step; default 5 (50 ms, 20 Hz).
``render_mode``         ``None`` or ``"rgb_array"`` (400x400 top-down image).
``privileged``          ground-truth observation (ablations only); default False.
``team_reward``         follower: add the leader's tracking term to its reward; default False.
``max_episode_seconds`` truncate after this much simulated time; default: the scenario's end.
``record_trace``        keep the closed loop's full trace (for :meth:`TandemLiftEnv.metrics`).
``gains``               the baseline's gains: ``"tuned"`` (default, re-tuned for this plant)
                        or ``"paper"`` (the paper's published numbers); see ``gains.rs``.

Actions
-------
``Box(-1, 1, (2,), float32)`` (clipped into the box), the learned UAV's desired horizontal cable
force on the payload, in its own estimate of the payload frame, held over the step:

==============  ================================  ==========================================
role            ``replace``                       ``residual`` (added to the baseline's force)
==============  ================================  ==========================================
leader          F_x in [-2.6, 2.0] N,              +-1 N per component
                F_y in [-7, 10] N (affine)
follower        F_x, F_y in [-2, 2] N              +-1 N per component
==============  ================================  ==========================================

Observations
------------
``Box(-10, 10, (24,))`` for the leader and ``(15,)`` for the follower, float32, from that UAV's
own stack only (the follower's never holds the reference, the payload IMU or leader data).
Vectors are in the UAV's own estimate of the payload frame (leader: UKF 2's x^B; follower: its
axis estimate); non-finite entries become 0; all zeros until the estimators start.

Leader (B^ = UKF 2's payload frame):

===  ==============================================================  ===========  =======
idx  meaning                                                         unit/scale   frame
===  ==============================================================  ===========  =======
0,1  tracking errors x_e, y_e of c2 (eq 6), from UKF 2's p_c2        m            B^
2,3  sin, cos of theta_e = theta_r - theta^                          -            -
4    reference speed v_r (eq 5)                                      m/s          -
5    reference yaw rate w_r                                          rad/s        -
6,7  reference acceleration of c2                                    m/s^2        B^
8    UKF 2's speed v^ of c1 along x^B (eq 39)                        m/s          B^
9    UKF 2's yaw rate w^                                             rad/s        -
10,  UKF 2's follower cable force on the payload F^_F x, y           N / 2        B^
11
12,  UKF 1's own cable force on the payload F^_L x, y                N / 2        B^
13
14   F^_L z - m_p g / 2                                              N / 2        world z
15,  own velocity (UKF 1), horizontal                                m/s          B^
16
17   own vertical velocity                                           m/s          world z
18,  own position minus UKF 2's p_c1, horizontal                     m / l1       B^
19
20   own altitude minus its set point z_r + l1                       m / 0.1      world z
21,  horizontal force commanded at the last outer step               N / 5        B^
22
23   valid: 1 once UKF 1 and UKF 2 have estimates                    -            -
===  ==============================================================  ===========  =======

Follower (A^ = its axis estimate, y = e3 x x):

===  ==============================================================  ===========  =======
idx  meaning                                                         unit/scale   frame
===  ==============================================================  ===========  =======
0,1  f^_x, f^_y: its UKF's cable force on the payload                N / 2        A^
2    F^_F z - m_p g / 2                                              N / 2        world z
3,4  own velocity (UKF), horizontal                                  m/s          A^
5    own vertical velocity                                           m/s          world z
6    own altitude minus its set point z_r + l2                       m / 0.1      world z
7    lean error e = y - y_d (eq 51)                                  m / l2       -
8    filtered e'                                                     m/s / 0.5    -
9    signed curvature of its own path, clipped to +-5                1/m          -
10   normal acceleration a_n = v^2 kappa                             m/s^2        -
11   trigger enabled (eq 47), 0 or 1                                 -            -
12,  horizontal force commanded at the last outer step               N / 2        A^
13
14   valid: 1 once its UKF has an estimate                           -            -
===  ==============================================================  ===========  =======

``privileged=True`` keeps the layout with every estimate replaced by its ground truth.

Rewards, ends, info
-------------------
Per step in [0, 1], ground truth at the step's end. Leader: ``0.5 exp(-(x_e^2+y_e^2)/0.25) +
0.5 exp(-theta_e^2/0.25)``. Follower: ``0.5 exp(-F_Fx^2/0.25) + 0.5 exp(-v_c2y^2/0.04)``, with
``team_reward`` averaged with the leader's term. ``terminated``: the closed loop failed (crash,
slack cable beyond 0.5 s, c2 more than 5 m off, tilt over 60 deg) or a stack hit a numerical
error; ``truncated``: the scenario (or ``max_episode_seconds``) ended. ``info`` holds ``t``,
ground-truth ``x_e``, ``y_e``, ``theta_e``, ``F_Fx``, ``v_c2y``, ``baseline_action`` and, at an
episode's end, ``reason``.

Baseline as a policy
--------------------
:func:`baseline_policy` returns ``obs -> action``; its actions are :class:`BaselineAction` arrays
that every env here recognises and executes as "no override" (``ForceOverride::None``), so a run
with it is bit-identical to ``_core.BaselineRun``. Their numbers are the baseline's force of the
last outer step mapped into action units (zeros in ``residual`` mode); the force the baseline
will compute at the next outer step cannot be known before it runs, so executing those numbers
as a plain array would only approximate the baseline.

Errors
------
A bad keyword: ``TypeError``. A bad keyword value (unknown scenario, mode, non-positive
duration): ``ValueError``. An action of the wrong shape: ``ValueError``; of a non-floating
dtype: ``TypeError``; with NaN or inf: ``ValueError``. Files that cannot be read or parsed, and
anything the Rust core refuses: ``tandemlift.TandemLiftError``. A Rust panic surfaces as
``TandemLiftError``, never as a crash.
"""

from __future__ import annotations

import secrets
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from tandemlift import _core, render

__all__ = [
    "ROLES",
    "BaselineAction",
    "TandemLiftEnv",
    "TandemLiftVectorEnv",
    "baseline_policy",
    "make_sb3_vec_env",
]

#: Registered ids and the UAV each lets the agent fly.
ROLES = {"TandemLift/Leader-v0": "leader", "TandemLift/Follower-v0": "follower"}

_INFO_KEYS = list(_core.NativeVecEnv.info_keys())
_SCALAR_INFO = [k for k in _INFO_KEYS if not k.startswith("baseline_action")]
# (key, Gymnasium's "_key" mask key) of every per-env scalar in the vector env's info dict.
_VECTOR_INFO_KEYS = [(k, "_" + k) for k in _INFO_KEYS[:-2]]
_RENDER_SIZE = 400


class BaselineAction(np.ndarray):
    """An action array that tells the env to fly the baseline controller (see module docs)."""


def _config(
    scenario: str = "figure8",
    disturbance: str | None = None,
    scenario_file: str | None = None,
    action_mode: str = "replace",
    action_repeat: int = 5,
    privileged: bool = False,
    team_reward: bool = False,
    max_episode_seconds: float | None = None,
    record_trace: bool = False,
    gains: str = "tuned",
) -> dict[str, Any]:
    """Checks the keyword values shared by every env; returns the Rust core's keywords."""
    known = [*_core.scenario_names(), "random"]
    if not isinstance(scenario, str) or scenario not in known:
        raise ValueError(f"unknown scenario {scenario!r} (known: {', '.join(known)})")
    if disturbance is not None:
        ok = isinstance(disturbance, str) and (
            disturbance in ("none", "noise1", "noise2", "noise3") or disturbance.endswith(".toml")
        )
        if not ok:
            raise ValueError(
                f"disturbance={disturbance!r}: expected None, 'none', 'noise1'..'noise3' "
                "or a path to a .toml scenario file"
            )
    if action_mode not in ("replace", "residual"):
        raise ValueError(f"action_mode={action_mode!r}: expected 'replace' or 'residual'")
    if gains not in _core.gain_set_names():
        raise ValueError(f"gains={gains!r}: expected one of {_core.gain_set_names()}")
    if isinstance(action_repeat, bool) or not isinstance(action_repeat, (int, np.integer)):
        raise TypeError(f"action_repeat must be an int, got {type(action_repeat).__name__}")
    if not 1 <= int(action_repeat) <= 10_000:
        raise ValueError(f"action_repeat must be in 1..10000, got {action_repeat}")
    if max_episode_seconds is not None:
        m = float(max_episode_seconds)
        if not (np.isfinite(m) and m > 0):
            raise ValueError(f"max_episode_seconds must be finite and > 0, got {m}")
        max_episode_seconds = m
    return dict(
        scenario=scenario,
        disturbance=disturbance,
        scenario_file=None if scenario_file is None else str(scenario_file),
        action_mode=action_mode,
        action_repeat=int(action_repeat),
        privileged=bool(privileged),
        team_reward=bool(team_reward),
        max_episode_seconds=max_episode_seconds,
        record_trace=bool(record_trace),
        gains=gains,
    )


def _check_render_mode(render_mode: str | None) -> None:
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode={render_mode!r}: expected None or 'rgb_array'")


def _actions(actions: Any, n: int) -> tuple[np.ndarray, bool]:
    """(n, 2) float32 actions and whether they stand for the baseline. Dtype and shape are
    checked here; NaN and inf are caught by the Rust core's scan, which raises ValueError."""
    baseline = isinstance(actions, BaselineAction)
    if (
        type(actions) is np.ndarray
        and actions.dtype == np.float32
        and actions.shape == (n, 2)
        and actions.flags.c_contiguous
    ):
        # The common case (a policy's batch) goes to Rust as is.
        return actions, False
    a = np.asarray(actions)
    if not (np.issubdtype(a.dtype, np.floating)):
        raise TypeError(f"actions must be floating point (float32), got dtype {a.dtype}")
    if a.size != 2 * n or a.shape not in ((2,), (n, 2)) or (a.shape == (2,) and n != 1):
        want = "(2,)" if n == 1 else f"({n}, 2)"
        raise ValueError(f"actions must have shape {want}, got {a.shape}")
    return np.ascontiguousarray(a.reshape(n, 2), dtype=np.float32), baseline


class _Batch:
    """The Rust batch with its preallocated result arrays."""

    def __init__(self, n: int, role: str, autoreset: str, cfg: dict[str, Any]):
        self.core = _core.NativeVecEnv(
            n, role, autoreset=autoreset, entropy=secrets.randbits(63), **cfg
        )
        d = self.core.obs_dim
        self.n = n
        self.obs = np.zeros((n, d), np.float32)
        self.rewards = np.zeros(n, np.float64)
        self.terminated = np.zeros(n, np.bool_)
        self.truncated = np.zeros(n, np.bool_)
        self.info = np.zeros((n, len(_INFO_KEYS)), np.float64)
        self.same_step = autoreset == "same_step"
        self.final_obs = np.zeros((n, d), np.float32) if self.same_step else None
        self.autoreset = np.zeros(n, np.bool_) if self.same_step else None
        self.ended: list[tuple[int, str]] = []

    def reset(self, seeds: list[int | None], mask: np.ndarray | None = None) -> None:
        m = None if mask is None else [bool(v) for v in mask]
        self.core.reset(seeds, self.obs, self.info, m)

    def step(self, actions: Any) -> None:
        a, baseline = _actions(actions, self.n)
        self.ended = self.core.step(
            a,
            baseline,
            self.obs,
            self.rewards,
            self.terminated,
            self.truncated,
            self.info,
            self.final_obs,
            self.autoreset,
        )

    def info_row(self, i: int) -> dict[str, Any]:
        row = self.info[i]
        out: dict[str, Any] = {
            k: float(v) for k, v in zip(_INFO_KEYS, row, strict=True) if k in _SCALAR_INFO
        }
        out["baseline_action"] = row[-2:].astype(np.float32)
        return out


def _seed_list(seed: int | list[int | None] | None, n: int) -> list[int | None]:
    if seed is None:
        return [None] * n
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        if seed < 0:
            raise ValueError(f"seed must be non-negative, got {seed}")
        return [int(seed) + i for i in range(n)]
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"{len(seeds)} seeds for {n} envs")
    for s in seeds:
        if s is not None and (not isinstance(s, (int, np.integer)) or s < 0):
            raise ValueError(f"seeds must be non-negative ints or None, got {s!r}")
    return [None if s is None else int(s) for s in seeds]


class _Renderer:
    """Reference path and c2 trail of one sub-env, drawn by :mod:`tandemlift.render`."""

    def __init__(self) -> None:
        self.path: np.ndarray | None = None
        self.trail: list[tuple[float, float]] = []

    def restart(self, core: Any, i: int) -> None:
        self.path = core.reference_path(i, 400)
        self.trail = []
        self.record(core, i)

    def record(self, core: Any, i: int) -> None:
        c2 = core.render_state(i)["c2"]
        self.trail.append((c2[0], c2[1]))

    def frame(self, core: Any, i: int) -> np.ndarray:
        return render.draw(
            core.render_state(i), self.path, np.asarray(self.trail), size=_RENDER_SIZE
        )


class TandemLiftEnv(gym.Env):
    """One TandemLift episode with a learned leader or follower (see the module docs for the
    keywords, spaces, rewards and errors). Stepping after ``terminated`` or ``truncated``
    without ``reset()`` raises ``TandemLiftError``."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, role: str = "leader", render_mode: str | None = None, **kwargs: Any):
        if role not in ("leader", "follower"):
            raise ValueError(f"role={role!r}: expected 'leader' or 'follower'")
        _check_render_mode(render_mode)
        self.role = role
        self.render_mode = render_mode
        self._batch = _Batch(1, role, "disabled", _config(**kwargs))
        core = self._batch.core
        lim = core.obs_limit
        self.observation_space = spaces.Box(-lim, lim, (core.obs_dim,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / core.step_seconds)}
        self._renderer = _Renderer()

    @property
    def core(self) -> Any:
        """The underlying ``_core.NativeVecEnv`` (one sub-env, index 0)."""
        return self._batch.core

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._batch.reset(_seed_list(seed, 1))
        if self.render_mode is not None:
            self._renderer.restart(self.core, 0)
        return self._batch.obs[0].copy(), self._batch.info_row(0)

    def step(self, action: Any):
        b = self._batch
        b.step(action)
        info = b.info_row(0)
        for _, reason in b.ended:
            info["reason"] = reason
        if self.render_mode is not None:
            self._renderer.record(self.core, 0)
        return (
            b.obs[0].copy(),
            float(b.rewards[0]),
            bool(b.terminated[0]),
            bool(b.truncated[0]),
            info,
        )

    def render(self) -> np.ndarray | None:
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


class TandemLiftVectorEnv(VectorEnv):
    """A batch of TandemLift episodes stepped natively in Rust (one call per batch step, GIL
    released, rayon over cores; see the module docs for keywords and spaces).

    Autoreset: Gymnasium 1.x's default ``AutoresetMode.NEXT_STEP``. The step in which a sub-env
    terminates or truncates returns that episode's last observation; the *next* step ignores
    that sub-env's action, resets it (with the next seed of its own stream) and returns the new
    episode's first observation with reward 0 and terminated = truncated = False.

    Seeding: ``reset(seed=s)`` seeds sub-env ``i`` with ``s + i`` (a list gives each its own), so
    sub-env ``i`` equals ``gym.make(id).reset(seed=s + i)`` bit for bit, whatever the number of
    threads (``RAYON_NUM_THREADS``).

    ``infos`` maps ``t``, ``x_e``, ``y_e``, ``theta_e``, ``F_Fx``, ``v_c2y`` to (N,) arrays,
    ``baseline_action`` to (N, 2), and, in a step where episodes ended, ``reason`` to an object
    array ('' for the others); each key ``k`` has its mask ``_k``."""

    metadata = {
        "render_modes": ["rgb_array"],
        "render_fps": 20,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        role: str = "leader",
        render_mode: str | None = None,
        **kwargs: Any,
    ):
        if role not in ("leader", "follower"):
            raise ValueError(f"role={role!r}: expected 'leader' or 'follower'")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs must be an int, got {type(num_envs).__name__}")
        if num_envs < 1:
            raise ValueError(f"num_envs must be at least 1, got {num_envs}")
        _check_render_mode(render_mode)
        self.role = role
        self.render_mode = render_mode
        self.num_envs = int(num_envs)
        self._batch = _Batch(self.num_envs, role, "next_step", _config(**kwargs))
        core = self._batch.core
        lim = core.obs_limit
        self.single_observation_space = spaces.Box(-lim, lim, (core.obs_dim,), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / core.step_seconds)}
        self._all = np.ones(self.num_envs, np.bool_)
        self._renderers = [_Renderer() for _ in range(self.num_envs)]
        self._needs_restart = np.zeros(self.num_envs, np.bool_)

    @property
    def core(self) -> Any:
        """The underlying ``_core.NativeVecEnv``."""
        return self._batch.core

    def _infos(self) -> dict[str, Any]:
        b = self._batch
        infos: dict[str, Any] = {}
        # One copy for every key: each value is a contiguous row of the transposed table.
        cols = b.info[:, :-2].T.copy()
        for j, (k, mask_key) in enumerate(_VECTOR_INFO_KEYS):
            infos[k] = cols[j]
            infos[mask_key] = self._all
        infos["baseline_action"] = b.info[:, -2:].astype(np.float32)
        infos["_baseline_action"] = self._all
        if b.ended:
            reason = np.full(self.num_envs, "", dtype=object)
            mask = np.zeros(self.num_envs, np.bool_)
            for i, r in b.ended:
                reason[i] = r
                mask[i] = True
            infos["reason"] = reason
            infos["_reason"] = mask
        return infos

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        if self.closed:
            raise RuntimeError("reset() on a closed TandemLiftVectorEnv")
        super().reset(seed=seed)
        mask = None if options is None else options.get("reset_mask")
        if mask is not None:
            mask = np.asarray(mask, dtype=np.bool_)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"reset_mask must have shape ({self.num_envs},)")
        self._batch.ended = []
        self._batch.reset(_seed_list(seed, self.num_envs), mask)
        if self.render_mode is not None:
            for i in range(self.num_envs):
                if mask is None or mask[i]:
                    self._renderers[i].restart(self.core, i)
        return self._batch.obs.copy(), self._infos()

    def step(self, actions: Any):
        if self.closed:
            raise RuntimeError("step() on a closed TandemLiftVectorEnv")
        b = self._batch
        b.step(actions)
        if self.render_mode is not None:
            for i in range(self.num_envs):
                if self._needs_restart[i]:
                    self._renderers[i].restart(self.core, i)
                else:
                    self._renderers[i].record(self.core, i)
            self._needs_restart = b.terminated | b.truncated
        return (
            b.obs.copy(),
            b.rewards.copy(),
            b.terminated.copy(),
            b.truncated.copy(),
            self._infos(),
        )

    def render(self) -> tuple[np.ndarray, ...] | None:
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


def _native_batch(env: Any) -> _Batch:
    target = getattr(env, "unwrapped", env)
    batch = getattr(target, "_batch", None)
    if batch is None:
        raise TypeError(f"{type(env).__name__} is not (a wrapper of) a TandemLift env")
    return batch


def baseline_policy(env: Any):
    """The paper's controller as a policy of ``env`` (a TandemLift env, vector env or SB3 vec
    env, possibly wrapped): ``policy(obs) -> action``. The actions are :class:`BaselineAction`
    arrays, which the env executes as the baseline's own force (bit-identical to
    ``_core.BaselineRun``, see the module docs); pass them to ``env.step`` unchanged."""
    single = isinstance(getattr(env, "unwrapped", env), TandemLiftEnv)

    def policy(obs: Any = None) -> BaselineAction:
        a = np.asarray(_native_batch(env).core.baseline_actions(), np.float32)
        return (a[0] if single else a).view(BaselineAction)

    return policy


_SB3_CLASS: type | None = None


def _sb3_class() -> type:
    """Builds the SB3 ``VecEnv`` subclass on first use, so that ``import tandemlift`` does not
    import SB3 (and PyTorch)."""
    global _SB3_CLASS
    if _SB3_CLASS is not None:
        return _SB3_CLASS
    try:
        from stable_baselines3.common.vec_env import VecEnv as _SB3VecEnv
    except ImportError as e:  # pragma: no cover - SB3 is optional
        raise ImportError(
            "make_sb3_vec_env needs stable-baselines3 (pip install stable-baselines3)"
        ) from e

    class TandemLiftSB3VecEnv(_SB3VecEnv):
        """SB3 ``VecEnv`` over the native batch. SB3's convention: an ending sub-env is reset in
        the same step (in Rust); ``infos[i]["terminal_observation"]`` holds its last observation
        and ``infos[i]["TimeLimit.truncated"]`` says whether it was truncated. Infos of other
        sub-envs are empty. Wrap in ``VecMonitor`` for episode statistics."""

        def __init__(
            self, role: str, n_envs: int, seed: int | None = None, render_mode=None, **kw: Any
        ):
            if role not in ("leader", "follower"):
                raise ValueError(f"role={role!r}: expected 'leader' or 'follower'")
            _check_render_mode(render_mode)
            if isinstance(n_envs, bool) or not isinstance(n_envs, (int, np.integer)):
                raise TypeError(f"n_envs must be an int, got {type(n_envs).__name__}")
            if n_envs < 1:
                raise ValueError(f"n_envs must be at least 1, got {n_envs}")
            self.render_mode = render_mode
            self._batch = _Batch(int(n_envs), role, "same_step", _config(**kw))
            core = self._batch.core
            lim = core.obs_limit
            obs_space = spaces.Box(-lim, lim, (core.obs_dim,), np.float32)
            act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
            self._renderers = [_Renderer() for _ in range(int(n_envs))]
            super().__init__(int(n_envs), obs_space, act_space)
            self._actions: Any = None
            if seed is not None:
                self.seed(seed)

        def reset(self):
            self._batch.reset(list(self._seeds))
            self._reset_seeds()
            self._reset_options()
            if self.render_mode is not None:
                for i, r in enumerate(self._renderers):
                    r.restart(self._batch.core, i)
            return self._batch.obs.copy()

        def step_async(self, actions: np.ndarray) -> None:
            self._actions = actions

        def step_wait(self):
            b = self._batch
            b.step(self._actions)
            infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
            for i, reason in b.ended:
                infos[i]["terminal_observation"] = b.final_obs[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(b.truncated[i] and not b.terminated[i])
                infos[i]["reason"] = reason
                infos[i]["x_e"] = float(b.info[i, 1])
                infos[i]["y_e"] = float(b.info[i, 2])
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

        def close(self) -> None:
            self._batch = None

        def get_images(self):
            return [r.frame(self._batch.core, i) for i, r in enumerate(self._renderers)]

        def _indices(self, indices) -> list[int]:
            return list(self._get_indices(indices))

        def get_attr(self, attr_name: str, indices=None) -> list[Any]:
            return [getattr(self, attr_name) for _ in self._indices(indices)]

        def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
            setattr(self, attr_name, value)

        def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
            core = self._batch.core
            return [getattr(core, method_name)(i, *args, **kwargs) for i in self._indices(indices)]

        def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
            return [False for _ in self._indices(indices)]

    _SB3_CLASS = TandemLiftSB3VecEnv
    return _SB3_CLASS


def make_sb3_vec_env(env_id: str, n_envs: int = 1, seed: int | None = None, **kwargs: Any):
    """An SB3 ``VecEnv`` of ``n_envs`` sub-envs of ``env_id`` (``TandemLift/Leader-v0`` or
    ``TandemLift/Follower-v0``) on the native batch, seeded ``seed + i`` at the first reset;
    ``PPO("MlpPolicy", make_sb3_vec_env(...))`` trains on it directly."""
    if env_id not in ROLES:
        raise ValueError(f"unknown env id {env_id!r} (known: {', '.join(ROLES)})")
    return _sb3_class()(ROLES[env_id], n_envs, seed=seed, **kwargs)
