"""Co-train the leader and the follower with skrl's MAPPO on TandemLift's native team batch.

    python train/train_team.py train/configs/team/team.toml --out DIR [--no-progress]
        [--total-timesteps N] [--n-envs N] [--seed S] [--tensorboard ROOT]

Both UAVs learn at once, each with its own actor that sees only its own observation (the
spaces of ``TandemLift/Leader-v0`` and ``TandemLift/Follower-v0``); with ``[mappo] algorithm =
"mappo"`` each agent's critic sees the ground-truth state of ``TeamVectorEnv.state()``
(centralised training, decentralised execution), with ``"ippo"`` only its own observation.
There is no communication: at execution each actor maps its own observation to its own action.
The PPO implementation is skrl's (``skrl.multi_agents.torch.mappo.MAPPO``: GAE, clipped
surrogate, value clipping, preprocessors, optimisers, TensorBoard writer); this file holds the
environment wrapper (:class:`TeamSkrlEnv`), the networks, the rollout loop (skrl's
``SequentialTrainer`` with a ``train()`` that hands the agent each ended episode's final
observation and state, for the truncation bootstrap) and the export.

One config per run (``train/configs/team/*.toml``; ``train/team_config.py`` defines every key).
The run writes to ``--out`` (default ``train/policies/<config name>``):

* ``leader/`` and ``follower/``: each a policy folder that ``tandemlift evaluate`` loads as it
  loads a single-agent one, without unpickling anything (:mod:`tandemlift.evaluate`,
  :mod:`tandemlift.policies`): ``policy.pth`` (the actor's weights in the layout of SB3's
  ``MlpPolicy``; the per-agent value head of that layout is zero, since the critic that trained
  the actor is centralised and lives in the checkpoint), ``normalization.json`` (the actor's
  observation statistics) and ``training.json`` (the exact command, the full effective team
  config (``team_config``), the role's view of it in the single-agent schema (``config``, from
  which the network is rebuilt), seed, budget, wall time, the training curve, the versions of
  Python and the libraries, and the git commit);
* ``checkpoints/agent_<timesteps>.pt``: skrl's whole agent (both actors and critics, the
  optimisers and normalisers) for resuming; ``curve.png``; TensorBoard logs under
  ``runs/<name>`` (``--tensorboard``).

Before it returns, the run checks that each saved actor, loaded as ``tandemlift evaluate``
loads it, acts bit for bit as the trained one.
"""

from __future__ import annotations

import argparse
import json
import platform
import shlex
import signal
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import skrl
import torch
from skrl.envs.wrappers.torch.base import MultiAgentEnvWrapper
from skrl.memories.torch import RandomMemory
from skrl.models.torch import DeterministicMixin, GaussianMixin, Model
from skrl.multi_agents.torch import ExperimentCfg
from skrl.multi_agents.torch.ippo import IPPO, IPPO_CFG
from skrl.multi_agents.torch.mappo import MAPPO, MAPPO_CFG
from skrl.resources.preprocessors.torch import RunningStandardScaler
from skrl.trainers.torch import SequentialTrainer, SequentialTrainerCfg
from skrl.utils import set_seed
from team_config import ROLES, TeamConfig  # train/team_config.py (this script's folder)
from train_ppo import (
    apply_overrides,
    git_state,
    has_progress_bar,
    parse_run_arguments,
    run_parser,
)

import tandemlift
from tandemlift import evaluate
from tandemlift.envs import TeamVectorEnv

ENV_IDS = {"leader": "TandemLift/Leader-v0", "follower": "TandemLift/Follower-v0"}
ACTIVATIONS = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}


# --- Environment -----------------------------------------------------------------------------


def state_index(name: str) -> int:
    """Index of a leader observation component in ``TeamVectorEnv.state()`` (the leader's
    privileged observation comes first, in the layout of its observation)."""
    layout = tandemlift._core.observation_layout("leader")
    return [c["name"] for c in layout].index(name)


class TeamSkrlEnv(MultiAgentEnvWrapper):
    """skrl's multi-agent interface over a :class:`tandemlift.envs.TeamVectorEnv` (same-step
    autoreset): torch tensors in and out, per-agent ``(N, 1)`` rewards and episode flags, the
    ground-truth state for every agent, the reward of ``[reward]``, and each ended episode's
    final observations and state in ``infos["final_observations"]`` / ``["final_states"]``
    (``infos["final_mask"]``). Actions are float32 as sampled; the env clips them to [-1, 1]."""

    def __init__(self, cfg: TeamConfig) -> None:
        env = TeamVectorEnv(cfg.env.n_envs, autoreset_mode="same_step", **cfg.env.env_kwargs())
        super().__init__(env)
        self._device = torch.device("cpu")
        self.cfg = cfg
        self.seed = cfg.mappo.seed
        self._w = state_index("w_hat")
        self._w_r = state_index("w_r")
        self._v_r = state_index("v_r")
        self._y_e = state_index("y_e")
        self._sin_th = state_index("sin_theta_e")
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

    def shaped_rewards(self, rewards: dict[str, np.ndarray], state: np.ndarray) -> dict:
        """The rewards of ``[reward]`` from the env's and the state at the step's end."""
        r = self.cfg.reward
        out = {a: np.asarray(rewards[a], np.float64) for a in ROLES}
        if r.yaw_rate_weight:
            err = state[:, self._w].astype(np.float64) - state[:, self._w_r]
            bonus = r.yaw_rate_weight * np.exp(-(err**2) / r.yaw_rate_width**2)
            out = {a: out[a] + bonus for a in ROLES}
        if r.eta2_weight:
            x = state.astype(np.float64)
            w_d = x[:, self._w_r] + x[:, self._v_r] * r.eta2_k2 * x[:, self._y_e]
            eta2 = w_d + r.eta2_k3 * x[:, self._sin_th] - x[:, self._w]
            bonus = r.eta2_weight * np.exp(-(eta2**2) / r.eta2_width**2)
            out = {a: out[a] + bonus for a in ROLES}
        return out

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
        shaped = self.shaped_rewards(rewards, final_state)
        self._state = self._t(state)
        n = self.num_envs
        term = torch.as_tensor(np.asarray(terminated, bool)).view(n, 1)
        trunc = torch.as_tensor(np.asarray(truncated, bool)).view(n, 1)
        infos = dict(infos)
        infos["final_mask"] = mask
        infos["final_observations"] = {a: self._t(final_obs[a]) for a in ROLES}
        infos["final_states"] = {a: self._t(final_state) for a in ROLES}
        infos["env_rewards"] = rewards
        return (
            {a: self._t(obs[a]) for a in ROLES},
            {a: torch.as_tensor(shaped[a], dtype=torch.float32).view(n, 1) for a in ROLES},
            {a: term for a in ROLES},
            {a: trunc for a in ROLES},
            infos,
        )

    def render(self, *args, **kwargs) -> Any:
        return None

    def close(self) -> None:
        self._env.close()


# --- Networks --------------------------------------------------------------------------------


def mlp(n_in: int, arch: tuple[int, ...], activation: str) -> torch.nn.Sequential:
    """Linear / activation pairs, as SB3's ``MlpExtractor`` builds each of its two nets."""
    layers: list[torch.nn.Module] = []
    for width in arch:
        layers += [torch.nn.Linear(n_in, width), ACTIVATIONS[activation]()]
        n_in = width
    return torch.nn.Sequential(*layers)


class Actor(GaussianMixin, Model):
    """A diagonal Gaussian policy shaped as SB3's ``MlpPolicy`` actor: ``policy_net`` (the
    ``mlp_extractor.policy_net``), ``action_net`` and a state-independent ``log_std``, so its
    weights fill that layout key for key (:func:`sb3_state_dict`)."""

    def __init__(self, obs_space, act_space, arch, activation, log_std_init) -> None:
        Model.__init__(self, observation_space=obs_space, action_space=act_space, device="cpu")
        GaussianMixin.__init__(self, clip_actions=False, clip_log_std=True)
        self.policy_net = mlp(obs_space.shape[0], arch, activation)
        self.action_net = torch.nn.Linear(arch[-1] if arch else obs_space.shape[0], 2)
        self.log_std = torch.nn.Parameter(torch.full((act_space.shape[0],), float(log_std_init)))
        sb3_init(self.policy_net, self.action_net, 0.01)

    def compute(self, inputs, role=""):
        return self.action_net(self.policy_net(inputs["observations"])), {"log_std": self.log_std}


class Critic(DeterministicMixin, Model):
    """A value MLP on the ground-truth state (MAPPO) or the agent's observation (IPPO)."""

    def __init__(self, obs_space, state_space, act_space, arch, activation, centralised):
        Model.__init__(
            self,
            observation_space=obs_space,
            state_space=state_space,
            action_space=act_space,
            device="cpu",
        )
        DeterministicMixin.__init__(self, clip_actions=False)
        self.key = "states" if centralised else "observations"
        n_in = (state_space if centralised else obs_space).shape[0]
        self.value_net_body = mlp(n_in, arch, activation)
        self.value_net = torch.nn.Linear(arch[-1] if arch else n_in, 1)
        sb3_init(self.value_net_body, self.value_net, 1.0)

    def compute(self, inputs, role=""):
        return self.value_net(self.value_net_body(inputs[self.key])), {}


def sb3_init(body: torch.nn.Sequential, head: torch.nn.Linear, head_gain: float) -> None:
    """SB3's orthogonal initialisation (gain sqrt(2) in the body, ``head_gain`` at the head,
    zero biases), so both trainers start from the same kind of network."""
    for m in [*body, head]:
        if isinstance(m, torch.nn.Linear):
            gain = head_gain if m is head else np.sqrt(2)
            torch.nn.init.orthogonal_(m.weight, gain=gain)
            torch.nn.init.zeros_(m.bias)


class ObsNormalizer(RunningStandardScaler):
    """skrl's running observation statistics, applied with SB3 ``VecNormalize``'s arithmetic
    (float64 ``clip((x - mean) / sqrt(var + epsilon))``, then float32), so the saved
    ``normalization.json`` read by :mod:`tandemlift.evaluate` reproduces the trained actor bit
    for bit."""

    frozen = False
    """No statistics update while set (the actor's critic warm-up)."""

    def _compute(self, x, *, train=False, inverse=False):
        if inverse:  # pragma: no cover - observations are never scaled back
            return super()._compute(x, train=train, inverse=True)
        if train and not self.frozen:
            super()._compute(x, train=True)
        z = (x.double() - self.running_mean) / torch.sqrt(self.running_variance + self.epsilon)
        return torch.clamp(z, -self.clip_threshold, self.clip_threshold).float()


# --- Agent -----------------------------------------------------------------------------------


def build_agent(cfg: TeamConfig, env: TeamSkrlEnv, experiment: dict[str, Any] | None = None):
    """skrl's MAPPO (or IPPO) with one actor and one critic per role; ``experiment``: skrl's
    ``ExperimentCfg`` keywords (TensorBoard folder and interval; no checkpoints of its own)."""
    m = cfg.mappo
    centralised = m.algorithm == "mappo"
    models, memories = {}, {}
    for a in ROLES:
        obs_space, act_space = env.observation_spaces[a], env.action_spaces[a]
        models[a] = {
            "policy": Actor(obs_space, act_space, m.net_arch, m.activation_fn, m.log_std_init),
            "value": Critic(
                obs_space,
                env.state_spaces[a],
                act_space,
                m.critic_net_arch,
                m.activation_fn,
                centralised,
            ),
        }
        memories[a] = RandomMemory(memory_size=m.rollouts, num_envs=env.num_envs, device="cpu")
    cls, cfg_cls = (MAPPO, MAPPO_CFG) if centralised else (IPPO, IPPO_CFG)
    agent_cfg = cfg_cls(
        rollouts=m.rollouts,
        learning_epochs=m.learning_epochs,
        mini_batches=m.mini_batches,
        discount_factor=m.gamma,
        gae_lambda=m.gae_lambda,
        learning_rate=m.learning_rate,
        grad_norm_clip=m.grad_norm_clip,
        ratio_clip=m.ratio_clip,
        value_clip=m.value_clip,
        entropy_loss_scale=m.entropy_loss_scale,
        value_loss_scale=m.value_loss_scale,
        kl_threshold=m.kl_threshold,
        time_limit_bootstrap=m.time_limit_bootstrap,
        observation_preprocessor={a: ObsNormalizer if m.normalize_obs else None for a in ROLES},
        observation_preprocessor_kwargs={
            a: {"size": env.observation_spaces[a], "clip_threshold": m.clip_obs} for a in ROLES
        },
        value_preprocessor=RunningStandardScaler if m.normalize_value else None,
        value_preprocessor_kwargs={a: {"size": 1} for a in ROLES},
        # skrl 2.1.1 reads a dict-valued field as one entry per agent, so even the empty
        # keyword dicts must be given per agent (its defaults, {}, fail its own expand())
        learning_rate_scheduler_kwargs={a: {} for a in ROLES},
        state_preprocessor_kwargs={a: {} for a in ROLES},
        experiment=ExperimentCfg(
            **{"write_interval": 0, **(experiment or {}), "checkpoint_interval": 0}
        ),
    )
    if centralised:
        agent_cfg.state_preprocessor = RunningStandardScaler
        agent_cfg.state_preprocessor_kwargs = {a: {"size": env.state_space(a)} for a in ROLES}
    return cls(
        possible_agents=list(ROLES),
        models=models,
        memories=memories,
        observation_spaces=env.observation_spaces,
        state_spaces=env.state_spaces,
        action_spaces=env.action_spaces,
        device="cpu",
        cfg=agent_cfg,
    )


def warm_start(agent, cfg: TeamConfig) -> dict[str, str]:
    """Loads ``[init]``'s single-agent policy folders into the actors and their observation
    normalisers (pickle-free: ``policy.pth`` with weights_only, ``normalization.json``)."""
    done = {}
    for a in ROLES:
        folder = getattr(cfg.init, a)
        if folder is None:
            continue
        record = json.loads((Path(folder) / evaluate.TRAINING_FILE).read_text())
        env = record["config"]["env"]
        if env["id"] != ENV_IDS[a] or env.get("action_mode") != cfg.env.action_mode(a):
            raise ValueError(
                f"[init] {a}: {folder} is a {env['id']} {env.get('action_mode')} policy, "
                f"the team trains a {cfg.env.action_mode(a)} {a}"
            )
        evaluate.load_trained(Path(folder), a)  # every check of the pickle-free loader
        state = torch.load(Path(folder) / evaluate.WEIGHTS_FILE, weights_only=True)
        actor = agent.policies[a]
        actor.load_state_dict({k: state[sb3] for k, sb3 in actor_keys(actor).items()}, strict=True)
        norm = json.loads((Path(folder) / evaluate.NORMALIZATION_FILE).read_text())
        pre = agent._observation_preprocessor[a]
        if norm["norm_obs"] and isinstance(pre, ObsNormalizer):
            rms = norm["obs_rms"]
            pre.running_mean.copy_(torch.tensor(rms["mean"], dtype=torch.float64))
            pre.running_variance.copy_(torch.tensor(rms["var"], dtype=torch.float64))
            pre.current_count.fill_(float(rms["count"]))
        done[a] = str(folder)
    return done


# --- Export ----------------------------------------------------------------------------------


def actor_keys(actor: Actor) -> dict[str, str]:
    """Actor parameter name -> SB3 ``MlpPolicy`` state_dict key."""
    out = {}
    for k in actor.state_dict():
        if k.startswith("policy_net."):
            out[k] = "mlp_extractor." + k
        elif k.startswith("action_net.") or k == "log_std":
            out[k] = k
    return out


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
    """The role's view of the team config in ``train/config.py``'s schema (what
    :func:`tandemlift.evaluate.load_trained` rebuilds the actor and its env settings from)."""
    e, m = cfg.env, cfg.mappo
    return {
        "env": {
            "id": ENV_IDS[role],
            "n_envs": e.n_envs,
            "scenario": e.scenario,
            "action_mode": e.action_mode(role),
            "action_repeat": e.action_repeat,
            "max_episode_seconds": e.max_episode_seconds,
            "team_reward": e.team_reward if role == "follower" else False,
            "privileged": False,
        },
        "ppo": {
            "total_timesteps": m.total_timesteps,
            "policy": "MlpPolicy",
            "net_arch": list(m.net_arch),
            "activation_fn": m.activation_fn,
            "learning_rate": m.learning_rate,
            "n_steps": m.rollouts,
            "batch_size": e.n_envs * m.rollouts // m.mini_batches,
            "n_epochs": m.learning_epochs,
            "gamma": m.gamma,
            "gae_lambda": m.gae_lambda,
            "clip_range": m.ratio_clip,
            "ent_coef": m.entropy_loss_scale,
            "log_std_init": m.log_std_init,
            "normalize_obs": m.normalize_obs,
            "normalize_reward": False,
            "seed": m.seed,
        },
        "log": {"checkpoint_every": cfg.log.checkpoint_every},
    }


def normalization(pre: Any, obs_size: int, gamma: float, clip_obs: float) -> dict[str, Any]:
    """``normalization.json`` (the format of :func:`tandemlift.evaluate.normalization_record`)
    of an actor's observation normaliser (none: identity)."""
    if not isinstance(pre, ObsNormalizer):
        rec = evaluate.normalization_record(None, obs_size)
        return {**rec, "gamma": gamma}

    def floats(t: torch.Tensor) -> list[float]:
        return [float(x) for x in t.detach().cpu().double().numpy()]

    return {
        "format": evaluate.NORMALIZATION_FORMAT,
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
    (folder / evaluate.TRAINING_FILE).write_text(
        json.dumps({**record, "role": role, "config": role_config(cfg, role)}, indent=2) + "\n"
    )
    template, _ = evaluate.network_from_training(folder, role)
    state = sb3_state_dict(agent.policies[role], template.state_dict())
    torch.save(state, folder / evaluate.WEIGHTS_FILE)
    pre = agent._observation_preprocessor[role]
    size = agent.observation_spaces[role].shape[0]
    norm = normalization(pre, size, cfg.mappo.gamma, cfg.mappo.clip_obs)
    (folder / evaluate.NORMALIZATION_FILE).write_text(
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
        act = evaluate.load_trained(out / role, role).make_act(None)
        raw = [np.asarray(observations[role], np.float32)]
        norm = json.loads((out / role / evaluate.NORMALIZATION_FILE).read_text())["obs_rms"]
        mean, var = np.asarray(norm["mean"]), np.asarray(norm["var"])
        spread = np.sqrt(var + 1e-8) * rng.choice([1.0, 30.0], (64, 1))
        raw.append((mean + spread * rng.normal(size=(64, mean.size))).astype(np.float32))
        for x in np.concatenate(raw):
            want, got = trained_action(agent, role, x), act(x)
            if got.tobytes() != want.tobytes():
                raise RuntimeError(f"{out / role}: the saved actor acts {got}, trained {want}")


# --- Training loop ---------------------------------------------------------------------------


class Curve:
    """Per-agent episode returns and lengths of the finished episodes, one point per update."""

    def __init__(self, n_envs: int, window: int) -> None:
        self.window = window
        self.ret = {a: np.zeros(n_envs) for a in ROLES}
        self.env_ret = {a: np.zeros(n_envs) for a in ROLES}
        self.length = np.zeros(n_envs, dtype=np.int64)
        self.done: list[dict[str, float]] = []
        self.points: list[dict[str, float]] = []

    def step(self, rewards, env_rewards, terminated, truncated) -> None:
        for a in ROLES:
            self.ret[a] += rewards[a].numpy().ravel()
            self.env_ret[a] += np.asarray(env_rewards[a], np.float64)
        self.length += 1
        ended = np.flatnonzero(np.asarray(terminated) | np.asarray(truncated))
        for i in ended:
            ep = {f"return_{a}": float(self.ret[a][i]) for a in ROLES}
            ep.update({f"env_return_{a}": float(self.env_ret[a][i]) for a in ROLES})
            ep["length"] = float(self.length[i])
            ep["failed"] = float(bool(np.asarray(terminated)[i]))
            self.done.append(ep)
            for a in ROLES:
                self.ret[a][i] = self.env_ret[a][i] = 0.0
            self.length[i] = 0

    def point(self, timesteps: int, wall: float) -> dict[str, float] | None:
        eps = self.done[-self.window :]
        if not eps:
            return None
        p = {"timesteps": int(timesteps), "wall_s": float(wall), "episodes": len(self.done)}
        for key in eps[0]:
            p[f"mean_{key}"] = float(np.mean([e[key] for e in eps]))
        self.points.append(p)
        return p


class TeamTrainer(SequentialTrainer):
    """skrl's sequential trainer whose ``train()`` passes each ended episode's final
    observations and state as the transition's next ones (skrl's own loop passes the reset
    episode's first, which biases the truncation bootstrap), records the training curve and
    saves checkpoints."""

    def __init__(self, *, env, agents, cfg, team_cfg: TeamConfig, out: Path) -> None:
        super().__init__(env=env, agents=agents, cfg=cfg)
        self.team_cfg = team_cfg
        self.out = out
        self.curve = Curve(env.num_envs, team_cfg.log.curve_window)
        self.last_obs: dict[str, np.ndarray] = {}

    def train(self) -> None:
        import tqdm

        agent, env, n_iter = self.agents, self.env, self.cfg.timesteps
        agent.enable_training_mode(True)
        n = env.num_envs
        obs, _ = env.reset()
        states = env.state()
        self.last_obs = {a: obs[a].numpy() for a in ROLES}
        self.iterations = 0
        t0 = time.perf_counter()
        bar = tqdm.tqdm(
            range(n_iter), disable=self.cfg.disable_progressbar, file=sys.stdout, unit_scale=n
        )
        self.interrupted_at = None
        try:
            self._loop(bar, obs, states, t0, n_iter)
        except KeyboardInterrupt:  # Ctrl-C (SIGINT): keep what was trained so far
            self.interrupted_at = self.iterations * n
            print(f"interrupted after {self.interrupted_at} team steps: saving", flush=True)
        self.wall = time.perf_counter() - t0
        self.save_checkpoint(self.iterations * n)

    def _loop(self, bar, obs, states, t0: float, n_iter: int) -> None:
        agent, env = self.agents, self.env
        n = env.num_envs
        every = self.team_cfg.log.checkpoint_every
        rollouts = self.team_cfg.mappo.rollouts
        warmup = self.team_cfg.mappo.critic_warmup
        self.freeze_actors(warmup > 0)
        for it in bar:
            if warmup > 0 and it * n >= warmup:
                self.freeze_actors(False)
                warmup = 0
            agent.pre_interaction(timestep=it, timesteps=n_iter)
            with torch.no_grad():
                actions, _ = agent.act(obs, states, timestep=it, timesteps=n_iter)
                next_obs, rewards, terminated, truncated, infos = env.step(actions)
                next_states = env.state()
                self.curve.step(
                    rewards, infos["env_rewards"], terminated["leader"], truncated["leader"]
                )
                agent.record_transition(
                    observations=obs,
                    states=states,
                    actions=actions,
                    rewards=rewards,
                    next_observations=infos["final_observations"],
                    next_states=infos["final_states"],
                    terminated=terminated,
                    truncated=truncated,
                    infos={},
                    timestep=it,
                    timesteps=n_iter,
                )
            agent.post_interaction(timestep=it, timesteps=n_iter)
            obs, states = next_obs, next_states
            self.last_obs = {a: obs[a].numpy() for a in ROLES}
            self.iterations = it + 1
            steps = (it + 1) * n
            if (it + 1) % rollouts == 0:
                p = self.curve.point(steps, time.perf_counter() - t0)
                if p is not None:
                    bar.set_postfix(
                        ret_l=f"{p['mean_env_return_leader']:.0f}",
                        ret_f=f"{p['mean_env_return_follower']:.0f}",
                        fail=f"{p['mean_failed']:.2f}",
                    )
                    if agent.write_interval > 0:
                        for key, v in p.items():
                            if key.startswith("mean_"):
                                agent.writer.add_scalar(
                                    tag=f"Team / {key[5:]}", value=v, timestep=it
                                )
            if every > 0 and steps // every > (steps - n) // every:
                self.save_checkpoint(steps)

    def freeze_actors(self, frozen: bool) -> None:
        """Stops (or restarts) the actors' learning: their parameters get no gradient, so
        skrl's Adam steps leave them as they are, and their observation statistics stay as
        they are, while the critics learn."""
        for a in ROLES:
            self.agents.policies[a].requires_grad_(not frozen)
            pre = self.agents._observation_preprocessor[a]
            if isinstance(pre, ObsNormalizer):
                pre.frozen = frozen

    def save_checkpoint(self, steps: int) -> None:
        folder = self.out / "checkpoints"
        folder.mkdir(parents=True, exist_ok=True)
        self.agents.save(str(folder / f"agent_{steps}.pt"))


# --- Run -------------------------------------------------------------------------------------


def versions() -> dict[str, str]:
    import pettingzoo

    return {
        "tandemlift": tandemlift.__version__,
        "python": platform.python_version(),
        "skrl": skrl.__version__,
        "pettingzoo": pettingzoo.__version__,
        "torch": str(torch.__version__),
        "gymnasium": gymnasium.__version__,
        "numpy": np.__version__,
    }


def save_curve_png(curve: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    for a in ROLES:
        ax.plot(
            [c["timesteps"] for c in curve],
            [c[f"mean_env_return_{a}"] for c in curve],
            label=f"{a} (env reward)",
        )
    ax.set_xlabel("team timesteps")
    ax.set_ylabel(f"mean episode return (last {curve[0]['episodes'] if curve else 0}+)")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def trainer_name(cfg: TeamConfig) -> str:
    return f"skrl {skrl.__version__} {cfg.mappo.algorithm.upper()} (train/train_team.py)"


def effective_config(args: argparse.Namespace) -> TeamConfig:
    """The config file with the command line's overrides applied (type-checked again)."""
    return apply_overrides(TeamConfig.from_toml(args.config), args, "mappo")


def train(args: argparse.Namespace, cfg: TeamConfig) -> Path:
    name = Path(args.config).stem
    m = cfg.mappo
    out = Path(args.out) if args.out else Path("train/policies") / name
    out.mkdir(parents=True, exist_ok=True)
    git_commit, git_dirty = git_state(Path(__file__).resolve().parent)
    torch.set_num_threads(m.torch_threads)
    set_seed(m.seed)

    env = TeamSkrlEnv(cfg)
    experiment: dict[str, Any] = {}
    try:
        import tensorboard  # noqa: F401

        experiment = {
            "directory": str(Path(args.tensorboard or "runs")),
            "experiment_name": name,
            "write_interval": m.rollouts,  # iterations: once per update
        }
    except ImportError:
        pass
    agent = build_agent(cfg, env, experiment)
    n_iter = max(m.total_timesteps // env.num_envs, 1)
    trainer_cfg = SequentialTrainerCfg(
        timesteps=n_iter,
        headless=True,
        disable_progressbar=args.no_progress or not has_progress_bar(),
        close_environment_at_exit=False,
    )
    trainer = TeamTrainer(env=env, agents=agent, cfg=trainer_cfg, team_cfg=cfg, out=out)
    warm = warm_start(agent, cfg)
    signal.signal(signal.SIGTERM, _interrupt)  # `kill PID` stops and saves, as Ctrl-C does
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:  # a background job: make it count
        signal.signal(signal.SIGINT, _interrupt)
    trainer.train()
    wall = trainer.wall
    steps = trainer.iterations * env.num_envs
    record = {
        "command": "python " + " ".join(shlex.quote(a) for a in sys.argv),
        "config_file": str(args.config),
        "trainer": trainer_name(cfg),
        "team_config": cfg.to_dict(),
        "warm_start": warm,
        "seed": m.seed,
        "total_timesteps": steps,
        "interrupted_at": trainer.interrupted_at,
        "wall_seconds": wall,
        "steps_per_second": steps / wall if wall > 0 else None,
        "curve": trainer.curve.points,
        "versions": versions(),
        "git_commit": git_commit,
        "git_dirty": git_dirty,
    }
    for role in ROLES:
        save_actor(agent, cfg, role, out / role, record)
    check_saved(agent, out, trainer.last_obs)
    save_curve_png(trainer.curve.points, out / "curve.png", f"skrl {m.algorithm}, seed {m.seed}")
    env.close()
    print(f"trained {name}: {steps} team steps in {wall:.0f} s ({steps / wall:.0f}/s) -> {out}")
    return out


def export_checkpoint(args: argparse.Namespace, cfg: TeamConfig) -> Path:
    """Writes the policy folders of a checkpoint of this config's run (``--export-checkpoint``):
    skrl's ``agent.load`` (a torch pickle: only for checkpoints you trust, such as your own)."""
    out = Path(args.out)
    env = TeamSkrlEnv(cfg)
    try:
        agent = build_agent(cfg, env)
        agent.init(trainer_cfg=SequentialTrainerCfg(timesteps=1))
        agent.load(str(args.export_checkpoint))
        steps = int(Path(args.export_checkpoint).stem.rsplit("_", 1)[-1])
        record = {
            "command": "python " + " ".join(shlex.quote(a) for a in sys.argv),
            "config_file": str(args.config),
            "trainer": trainer_name(cfg),
            "team_config": cfg.to_dict(),
            "checkpoint": str(args.export_checkpoint),
            "seed": cfg.mappo.seed,
            "total_timesteps": steps,
            "versions": versions(),
        }
        obs, _ = env.reset()
        for role in ROLES:
            save_actor(agent, cfg, role, out / role, record)
        check_saved(agent, out, {a: obs[a].numpy() for a in ROLES})
    finally:
        env.close()
    print(f"exported {args.export_checkpoint} -> {out}")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = run_parser(__doc__, "TOML config (train/configs/team/team.toml)")
    parser.add_argument(
        "--export-checkpoint",
        type=Path,
        default=None,
        metavar="AGENT_PT",
        help="do not train: write the policy folders of this run's checkpoint to --out",
    )
    args, cfg = parse_run_arguments(parser, argv, effective_config)
    if args.export_checkpoint is not None:
        if args.out is None:
            parser.error("--export-checkpoint needs --out")
        export_checkpoint(args, cfg)
        return 0
    train(args, cfg)
    return 0


if __name__ == "__main__":
    sys.exit(main())
