"""Train a PPO leader or follower on TandemLift's native vector environment.

    python train/train_ppo.py train/configs/leader.toml [--total-timesteps N] [--out DIR]

One config per task (``train/configs/*.toml``); ``train/config.py`` defines every key, its type
and its default (an unknown or mistyped key is an error). The run writes to ``--out`` (default
``train/policies/<config name>``): what ``tandemlift evaluate`` loads, without unpickling anything
(see :mod:`tandemlift.evaluate`): ``policy.pth`` (the network's weights), ``normalization.json``
(the observation-normalisation statistics the policy needs) and ``training.json`` (the exact
command, the full effective config with defaults and command-line overrides, from which the
network is rebuilt, seed, budget, wall time, the training curve, the versions of Python and the
libraries, and the git commit); SB3's own pickles for resuming training, ``model.zip`` (the PPO
model, also saved under ``checkpoints/``) and ``vecnormalize.pkl`` (the ``VecNormalize``
wrapper); and ``curve.png``. Before it returns, the run checks that the saved policy, loaded as
``tandemlift evaluate`` loads it, acts bit for bit as the trained model. TensorBoard logs go to
``runs/<name>`` (``--tensorboard``). Runs on Python 3.10+.

``main(argv)`` is also the function ``train/sweep.py`` calls for each Ray Tune trial, in the
trial's process; ``training.json`` then records ``argv`` as the command that reruns the trial.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import shlex
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
import stable_baselines3
import torch
from config import RewardConfig, TrainConfig  # train/config.py (this folder is on sys.path)
from reward_terms import RewardTerms  # train/reward_terms.py
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecMonitor, VecNormalize

import tandemlift
from tandemlift import policy_files
from tandemlift.envs import make_sb3_vec_env
from tandemlift.envs._batch import native_batch
from tandemlift.roles import ROLE_OF_ENV_ID


class CurveCallback(BaseCallback):
    """Records the mean episode return and length after every rollout (the training curve)."""

    def __init__(self) -> None:
        super().__init__()
        self.curve: list[dict[str, float]] = []
        self.t0 = time.perf_counter()

    def _on_training_start(self) -> None:
        self.t0 = time.perf_counter()

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        eps = list(self.model.ep_info_buffer)[-20:]
        if eps:
            self.curve.append(
                {
                    "timesteps": int(self.num_timesteps),
                    "mean_return": float(np.mean([e["r"] for e in eps])),
                    "mean_length": float(np.mean([e["l"] for e in eps])),
                    "wall_s": float(time.perf_counter() - self.t0),
                }
            )


def has_progress_bar() -> bool:
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


def tensorboard_dir(arg: str | None, name: str) -> str | None:
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        return None
    return str(Path(arg or "runs") / name)


def run_parser(doc: str, config_help: str) -> argparse.ArgumentParser:
    """The command line both trainers share (``doc``: the script's docstring): the config file
    and the overrides that :func:`apply_overrides` applies, the output folder and the logging
    switches."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("config", help=config_help)
    parser.add_argument("--total-timesteps", type=int, default=None, help="override the budget")
    parser.add_argument("--n-envs", type=int, default=None, help="override the number of envs")
    parser.add_argument("--seed", type=int, default=None, help="override the seed")
    parser.add_argument("--out", default=None, help="output folder")
    parser.add_argument("--tensorboard", default=None, help="TensorBoard root (default runs/)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def apply_overrides(cfg: Any, args: argparse.Namespace, algorithm: str) -> Any:
    """``cfg`` with the command line's overrides applied (type-checked again): ``--n-envs`` in
    ``[env]``, ``--total-timesteps`` and ``--seed`` in the ``algorithm`` table (``ppo`` or
    ``mappo``)."""
    budget: dict[str, Any] = {}
    if args.total_timesteps is not None:
        budget["total_timesteps"] = args.total_timesteps
    if args.seed is not None:
        budget["seed"] = args.seed
    env = {} if args.n_envs is None else {"n_envs": args.n_envs}
    return dataclasses.replace(
        cfg,
        env=dataclasses.replace(cfg.env, **env),
        **{algorithm: dataclasses.replace(getattr(cfg, algorithm), **budget)},
    )


def parse_run_arguments(
    parser: argparse.ArgumentParser,
    argv: list[str] | None,
    load: Callable[[argparse.Namespace], Any],
) -> tuple[argparse.Namespace, Any]:
    """The parsed command line and its config (``load``: the trainer's ``effective_config``); a
    bad config file or override is a usage error (exit 2) before any training starts."""
    args = parser.parse_args(argv)
    try:
        return args, load(args)
    except (OSError, ValueError) as e:
        parser.error(str(e))


def effective_config(args: argparse.Namespace) -> TrainConfig:
    """The config file with the command line's overrides applied (type-checked again)."""
    return apply_overrides(TrainConfig.from_toml(args.config), args, "ppo")


class RewardTermsVecEnv(VecEnvWrapper):
    """Adds the ``[reward]`` terms (``train/reward_terms.py``) to ``venv``'s rewards, from the
    ground-truth state of the native batch of ``source`` (the TandemLift vec env under
    ``venv``). The state is read after each step; a sub-env whose episode ended in that step
    has already been reset, so its terms come from its state before the step (one agent step
    earlier). The observations stay the env's own: the policy never sees the state."""

    def __init__(self, venv: VecEnv, source: VecEnv, cfg: RewardConfig) -> None:
        super().__init__(venv)
        self._core = native_batch(source).core
        self._terms = RewardTerms(cfg)
        self._state = np.zeros((self.num_envs, self._core.state_dim), np.float32)
        self._before = self._state.copy()

    def reset(self) -> np.ndarray:
        obs = self.venv.reset()
        self._core.states(self._state)
        return obs

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._before[:] = self._state
        self._core.states(self._state)
        state = np.where(np.asarray(dones, bool)[:, None], self._before, self._state)
        shaped = self._terms.add(np.asarray(rewards, np.float64), state)
        return obs, shaped.astype(np.float32), dones, infos


def make_env(cfg: TrainConfig) -> VecNormalize:
    """The training env: the native batch, episode statistics of the env's own reward
    (``VecMonitor``), the ``[reward]`` terms when any is on, and ``VecNormalize``."""
    raw = make_sb3_vec_env(
        cfg.env.id, n_envs=cfg.env.n_envs, seed=cfg.ppo.seed, **cfg.env.env_kwargs()
    )
    venv: VecEnv = VecMonitor(raw)
    if cfg.reward.any_term():
        venv = RewardTermsVecEnv(venv, raw, cfg.reward)
    return VecNormalize(
        venv,
        norm_obs=cfg.ppo.normalize_obs,
        norm_reward=cfg.ppo.normalize_reward,
        gamma=cfg.ppo.gamma,
    )


def versions() -> dict[str, str]:
    """Versions of Python and of the libraries a run depends on."""
    return {
        "tandemlift": tandemlift.__version__,
        "python": platform.python_version(),
        "stable_baselines3": stable_baselines3.__version__,
        "torch": str(torch.__version__),
        "gymnasium": gymnasium.__version__,
        "numpy": np.__version__,
    }


def _git(repo: Path, *args: str) -> str | None:
    try:
        done = subprocess.run(
            ["git", *args], cwd=repo, capture_output=True, text=True, timeout=30, check=True
        )
    except (OSError, subprocess.SubprocessError):  # no git, not a repository, ...
        return None
    return done.stdout


def git_state(repo: Path) -> tuple[str | None, bool | None]:
    """``(commit, dirty)`` of the repository holding ``repo``: ``git rev-parse HEAD`` and whether
    tracked files differ from it or untracked (non-ignored) files exist; ``None`` where git cannot
    tell. Never raises."""
    head = _git(repo, "rev-parse", "HEAD")
    if not head or not head.strip():
        return None, None
    status = _git(repo, "status", "--porcelain")
    return head.strip(), None if status is None else bool(status.strip())


def save_curve_png(curve: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    if curve:
        ax.plot([c["timesteps"] for c in curve], [c["mean_return"] for c in curve])
    ax.set_xlabel("timesteps")
    ax.set_ylabel("mean episode return (last 20)")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def check_saved_policy(out: Path, cfg: TrainConfig, model: PPO, env: VecNormalize) -> None:
    """The policy as ``tandemlift evaluate`` loads it from ``out`` (no pickle) acts bit for bit as
    ``model`` on ``env``'s normalised observations: the last batch and random ones around the
    statistics (some far out, clipped)."""
    loaded = policy_files.load_trained(out, ROLE_OF_ENV_ID[cfg.env.id]).make_act(None)
    rng = np.random.default_rng(0)
    raw = np.asarray(env.get_original_obs(), np.float32).reshape(-1, env.observation_space.shape[0])
    if cfg.ppo.normalize_obs:
        spread = np.sqrt(env.obs_rms.var + env.epsilon) * rng.choice([1.0, 30.0], (64, 1))
        far = env.obs_rms.mean + spread * rng.normal(size=(64, raw.shape[1]))
        raw = np.concatenate([raw, far.astype(np.float32)])
    for x in raw:
        want, _ = model.predict(env.normalize_obs(x), deterministic=True)
        got = loaded(x)
        if got.tobytes() != np.asarray(want, np.float32).tobytes():
            raise RuntimeError(f"{out}: the saved policy acts {got}, the trained model {want}")


def command_line(argv: list[str] | None) -> str:
    """The command that reruns this training: the process's own when ``argv`` is None (run as a
    script), else this script with ``argv`` (``main(argv)`` called from Python, e.g. a sweep)."""
    if argv is None:
        words = sys.argv
    else:
        script = os.path.relpath(__file__)
        words = [script if not script.startswith("..") else str(Path(__file__)), *argv]
    return "python " + " ".join(shlex.quote(str(a)) for a in words)


def build_model(cfg: TrainConfig, env: Any, **extra: Any) -> PPO:
    """SB3's PPO on ``env`` with ``cfg.ppo``'s hyperparameters and network (the one place that
    maps the config onto SB3's arguments; ``extra`` adds others, e.g. ``tensorboard_log``)."""
    ppo = cfg.ppo
    return PPO(
        ppo.policy,
        env,
        learning_rate=ppo.learning_rate,
        n_steps=ppo.n_steps,
        batch_size=ppo.batch_size,
        n_epochs=ppo.n_epochs,
        gamma=ppo.gamma,
        gae_lambda=ppo.gae_lambda,
        clip_range=ppo.clip_range,
        ent_coef=ppo.ent_coef,
        policy_kwargs={
            "net_arch": list(ppo.net_arch),
            "activation_fn": getattr(torch.nn, policy_files.ACTIVATIONS[ppo.activation_fn]),
            "log_std_init": ppo.log_std_init,
        },
        seed=ppo.seed,
        device="cpu",
        verbose=0,
        **extra,
    )


def train(args: argparse.Namespace, cfg: TrainConfig, command: str | None = None) -> Path:
    cfg_path = Path(args.config)
    name = cfg_path.stem
    ppo = cfg.ppo
    seed = ppo.seed
    out = Path(args.out) if args.out else Path("train/policies") / name
    out.mkdir(parents=True, exist_ok=True)
    git_commit, git_dirty = git_state(Path(__file__).resolve().parent)

    env = make_env(cfg)
    model = build_model(cfg, env, tensorboard_log=tensorboard_dir(args.tensorboard, name))
    curve = CurveCallback()
    callbacks = [curve]
    every = cfg.log.checkpoint_every
    if every > 0:
        n_envs = model.n_envs
        callbacks.append(
            CheckpointCallback(max(every // n_envs, 1), str(out / "checkpoints"), name_prefix=name)
        )
    t0 = time.perf_counter()
    model.learn(
        total_timesteps=ppo.total_timesteps,
        callback=CallbackList(callbacks),
        progress_bar=has_progress_bar() and not args.no_progress,
        tb_log_name=name,
    )
    wall = time.perf_counter() - t0
    model.save(out / "model.zip")
    env.save(str(out / "vecnormalize.pkl"))
    record = {
        "command": command or command_line(None),
        "config_file": str(cfg_path),
        "config": cfg.to_dict(),
        "seed": seed,
        "total_timesteps": int(model.num_timesteps),
        "wall_seconds": wall,
        "steps_per_second": model.num_timesteps / wall if wall > 0 else None,
        "curve": curve.curve,
        "versions": versions(),
        "git_commit": git_commit,
        "git_dirty": git_dirty,
    }
    (out / "training.json").write_text(json.dumps(record, indent=2) + "\n")
    policy_files.save_policy(out, model.policy, env)
    check_saved_policy(out, cfg, model, env)
    save_curve_png(curve.curve, out / "curve.png", f"PPO {name}, seed {seed}")
    env.close()
    print(f"trained {name}: {model.num_timesteps} steps in {wall:.0f} s -> {out}")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = run_parser(__doc__, "TOML config (train/configs/leader.toml, follower.toml)")
    args, cfg = parse_run_arguments(parser, argv, effective_config)
    train(args, cfg, command_line(argv))
    return 0


if __name__ == "__main__":
    sys.exit(main())
