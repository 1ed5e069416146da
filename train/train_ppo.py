"""Train a PPO leader or follower on TandemLift's native vector environment.

    python train/train_ppo.py train/configs/leader.toml [--total-timesteps N] [--out DIR]

One config per task (``train/configs/*.toml``). The run writes to ``--out`` (default
``train/policies/<config name>``): ``model.zip`` (the SB3 PPO policy), ``vecnormalize.pkl``
(observation-normalisation statistics the policy needs at evaluation), ``training.json`` (the
exact command, config, seed, budget, wall time and the training curve), ``curve.png``, and
checkpoints under ``checkpoints/``. TensorBoard logs go to ``runs/<name>`` (``--tensorboard``).
"""

from __future__ import annotations

import argparse
import json
import platform
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import tomllib
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback
from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

import tandemlift
from tandemlift.envs import make_sb3_vec_env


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


def load_config(path: Path) -> dict:
    with open(path, "rb") as f:
        cfg = tomllib.load(f)
    for section in ("env", "ppo"):
        if section not in cfg:
            raise SystemExit(f"{path}: missing [{section}] table")
    return cfg


def make_env(cfg: dict, seed: int) -> VecNormalize:
    env_cfg = dict(cfg["env"])
    env_id = env_cfg.pop("id")
    n_envs = env_cfg.pop("n_envs", 8)
    venv = VecMonitor(make_sb3_vec_env(env_id, n_envs=n_envs, seed=seed, **env_cfg))
    ppo = cfg["ppo"]
    return VecNormalize(
        venv,
        norm_obs=ppo.get("normalize_obs", True),
        norm_reward=ppo.get("normalize_reward", True),
        gamma=ppo.get("gamma", 0.99),
    )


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


def train(args: argparse.Namespace) -> Path:
    cfg_path = Path(args.config)
    cfg = load_config(cfg_path)
    name = cfg_path.stem
    ppo_cfg = dict(cfg["ppo"])
    if args.total_timesteps is not None:
        ppo_cfg["total_timesteps"] = args.total_timesteps
    if args.n_envs is not None:
        cfg["env"]["n_envs"] = args.n_envs
    seed = args.seed if args.seed is not None else int(ppo_cfg.get("seed", 0))
    out = Path(args.out) if args.out else Path("train/policies") / name
    out.mkdir(parents=True, exist_ok=True)

    env = make_env(cfg, seed)
    model = PPO(
        ppo_cfg.get("policy", "MlpPolicy"),
        env,
        learning_rate=ppo_cfg.get("learning_rate", 3e-4),
        n_steps=ppo_cfg.get("n_steps", 256),
        batch_size=ppo_cfg.get("batch_size", 512),
        n_epochs=ppo_cfg.get("n_epochs", 5),
        gamma=ppo_cfg.get("gamma", 0.99),
        gae_lambda=ppo_cfg.get("gae_lambda", 0.95),
        clip_range=ppo_cfg.get("clip_range", 0.2),
        ent_coef=ppo_cfg.get("ent_coef", 0.0),
        policy_kwargs={
            "net_arch": list(ppo_cfg.get("net_arch", [64, 64])),
            "log_std_init": ppo_cfg.get("log_std_init", 0.0),
        },
        tensorboard_log=tensorboard_dir(args.tensorboard, name),
        seed=seed,
        device="cpu",
        verbose=0,
    )
    curve = CurveCallback()
    callbacks = [curve]
    every = int(cfg.get("log", {}).get("checkpoint_every", 0))
    if every > 0:
        n_envs = model.n_envs
        callbacks.append(
            CheckpointCallback(max(every // n_envs, 1), str(out / "checkpoints"), name_prefix=name)
        )
    t0 = time.perf_counter()
    model.learn(
        total_timesteps=int(ppo_cfg["total_timesteps"]),
        callback=CallbackList(callbacks),
        progress_bar=has_progress_bar() and not args.no_progress,
        tb_log_name=name,
    )
    wall = time.perf_counter() - t0
    model.save(out / "model.zip")
    env.save(str(out / "vecnormalize.pkl"))
    record = {
        "command": "python " + " ".join(shlex.quote(a) for a in sys.argv),
        "config_file": str(cfg_path),
        "config": cfg,
        "seed": seed,
        "total_timesteps": int(model.num_timesteps),
        "wall_seconds": wall,
        "steps_per_second": model.num_timesteps / wall if wall > 0 else None,
        "curve": curve.curve,
        "versions": {
            "tandemlift": tandemlift.__version__,
            "python": platform.python_version(),
        },
    }
    (out / "training.json").write_text(json.dumps(record, indent=2) + "\n")
    save_curve_png(curve.curve, out / "curve.png", f"PPO {name}, seed {seed}")
    env.close()
    print(f"trained {name}: {model.num_timesteps} steps in {wall:.0f} s -> {out}")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", help="TOML config (train/configs/leader.toml, follower.toml)")
    parser.add_argument("--total-timesteps", type=int, default=None, help="override the budget")
    parser.add_argument("--n-envs", type=int, default=None, help="override the number of envs")
    parser.add_argument("--seed", type=int, default=None, help="override the seed")
    parser.add_argument("--out", default=None, help="output folder")
    parser.add_argument("--tensorboard", default=None, help="TensorBoard root (default runs/)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    train(parser.parse_args(argv))
    return 0


if __name__ == "__main__":
    sys.exit(main())
