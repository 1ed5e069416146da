"""Convert an old policy folder (SB3's pickles only) to the data-only format of ``tandemlift
evaluate``.

    python train/convert_policy.py FOLDER [FOLDER ...] [--force] [--observations N]

**Run it only on folders you trust**: it unpickles ``model.zip`` (``PPO.load``) and
``vecnormalize.pkl`` (``pickle.load``) once, here, the step the pickle-free format keeps out
of evaluation. It then writes next to them ``policy.pth`` (the network's state_dict, which
``torch.load(weights_only=True)`` reads) and ``normalization.json`` (the ``VecNormalize``
statistics and settings), see :mod:`tandemlift.policy_files`. Before writing, it checks that
the network :func:`tandemlift.policy_files.network_from_training` rebuilds from ``training.json``
and the env has the constructor parameters (spaces, ``net_arch``, activation, ...) of the pickled
one; after writing, that the new files give bit for bit the pickled policy's actions on ``N``
observations (a closed-loop flight, and random ones around the statistics, a third of them far
out, clipped); if they do not, it removes them and fails. ``training.json``, ``model.zip`` and
``vecnormalize.pkl`` (SB3's checkpoint for resuming training) and ``evaluation/`` are left as
they are.

Exit status 0 when every folder converted, 2 (with a one-line message per failed folder) if not.
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

from tandemlift import policy_files as pf
from tandemlift.roles import ENV_IDS, ROLE_OF_ENV_ID


class ConversionError(Exception):
    pass


def observations(policy: pf.Policy, role: str, n: int, stats: dict, seed: int = 0) -> np.ndarray:
    """``n`` observations: half from a closed-loop flight of ``policy`` (scenario ``noise2``),
    half drawn around the normalisation statistics with 1, 3 and 30 times their spread (the last
    mostly clipped to ``clip_obs``, with saturated actions)."""
    env = gym.make(ENV_IDS[role], **{**policy.env_kwargs, "scenario": "noise2"})
    act = policy.make_act(env)
    out = []
    try:
        obs, _ = env.reset(seed=seed)
        while len(out) < n - n // 2:
            out.append(np.asarray(obs, np.float32))
            obs, _, terminated, truncated, _ = env.step(act(obs))
            if terminated or truncated:
                seed += 1
                obs, _ = env.reset(seed=seed)
    finally:
        env.close()
    mean = np.asarray(stats["obs_rms"]["mean"])
    std = np.sqrt(np.asarray(stats["obs_rms"]["var"]) + stats["epsilon"])
    rng = np.random.default_rng(seed)
    scale = np.resize([1.0, 3.0, 30.0], n // 2)[:, None]
    noise = scale * rng.normal(size=(n // 2, mean.size))
    out.extend((mean + std * noise).astype(np.float32))
    return np.asarray(out, np.float32)


def check_network(folder: Path, role: str, model) -> None:
    """The network the pickle-free loader builds equals the pickled one in every constructor
    parameter (spaces, net_arch, activation, log_std_init, ...; the learning-rate schedule
    aside)."""
    built, _ = pf.network_from_training(folder, role)
    if type(model.policy) is not type(built):
        raise ConversionError(
            f"the model's policy is a {type(model.policy).__name__}, not {type(built).__name__}"
        )
    old = model.policy._get_constructor_parameters()
    new = built._get_constructor_parameters()
    for key in sorted(set(old) | set(new)):
        if key == "lr_schedule":
            continue
        if old.get(key) != new.get(key):
            raise ConversionError(
                f"{pf.TRAINING_FILE} and the env give {key}={new.get(key)!r}, the pickled "
                f"model has {old.get(key)!r}"
            )


def convert(folder: Path, force: bool, n_obs: int) -> str:
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    model_file, norm_file = (folder / f for f in pf.SB3_FILES)
    targets = [folder / pf.WEIGHTS_FILE, folder / pf.NORMALIZATION_FILE]
    if not model_file.is_file():
        raise ConversionError(f"{model_file}: missing")
    existing = [t.name for t in targets if t.exists()]
    if existing and not force:
        raise ConversionError(f"already has {', '.join(existing)} (--force to rewrite)")
    training = json.loads((folder / pf.TRAINING_FILE).read_text())
    env_id = training["config"]["env"]["id"]
    if env_id not in ROLE_OF_ENV_ID:
        raise ConversionError(f"{folder / pf.TRAINING_FILE}: unknown env id {env_id!r}")
    role = ROLE_OF_ENV_ID[env_id]
    model = PPO.load(model_file, device="cpu")
    norm = None
    if norm_file.exists():
        with open(norm_file, "rb") as f:
            norm = pickle.load(f)
        if not isinstance(norm, VecNormalize):
            raise ConversionError(f"{norm_file}: holds a {type(norm).__name__}")
    check_network(folder, role, model)
    old = pf.load_pickled(folder, role)
    written = pf.save_policy(folder, model.policy, norm)
    try:
        new = pf.load_trained(folder, role)
        stats = json.loads((folder / pf.NORMALIZATION_FILE).read_text())
        obs = observations(old, role, n_obs, stats)
        act_old, act_new = old.make_act(None), new.make_act(None)
        for i, x in enumerate(obs):
            a, b = act_old(x), act_new(x)
            if a.dtype != b.dtype or a.tobytes() != b.tobytes():
                raise ConversionError(f"observation {i}: action {b} differs from the pickled {a}")
    except BaseException:
        for p in written:
            p.unlink(missing_ok=True)
        raise
    return f"{role}, {len(obs)} observations give identical actions"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path, metavar="FOLDER")
    parser.add_argument("--force", action="store_true", help="rewrite existing new-format files")
    parser.add_argument(
        "--observations", type=int, default=600, help="observations compared (default 600)"
    )
    args = parser.parse_args(argv)
    if args.observations < 2:
        parser.error("--observations must be at least 2")
    status = 0
    for folder in args.folders:
        try:
            summary = convert(folder, args.force, args.observations)
        except Exception as exc:  # one line per folder, whatever went wrong
            msg = " ".join(f"{type(exc).__name__}: {exc}".split())
            if isinstance(exc, (ConversionError, pf.PolicyLoadError)):
                msg = " ".join(str(exc).split())
            print(f"convert_policy: error: {folder}: {msg}", file=sys.stderr)
            status = 2
            continue
        print(f"converted {folder}: wrote {pf.WEIGHTS_FILE}, {pf.NORMALIZATION_FILE} ({summary})")
    return status


if __name__ == "__main__":
    sys.exit(main())
