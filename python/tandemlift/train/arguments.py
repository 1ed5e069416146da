"""The command line every trainer shares: the config file, its overrides, the output folder and
the logging switches (:mod:`tandemlift.train.ppo`, :mod:`tandemlift.train.clone`,
:mod:`tandemlift.train.team`)."""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any


def run_parser(module: str, doc: str, config_help: str) -> argparse.ArgumentParser:
    """The parser of the trainer ``module`` (``doc``: its docstring): the config file and the
    overrides that :func:`apply_overrides` applies, the output folder and the logging
    switches."""
    parser = argparse.ArgumentParser(prog=f"python -m {module}", description=doc.splitlines()[0])
    parser.add_argument("config", help=config_help)
    parser.add_argument("--total-timesteps", type=int, default=None, help="override the budget")
    parser.add_argument("--n-envs", type=int, default=None, help="override the number of envs")
    parser.add_argument("--seed", type=int, default=None, help="override the seed")
    parser.add_argument("--out", default=None, help="output folder")
    parser.add_argument("--tensorboard", default=None, help="TensorBoard root (default runs/)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def apply_overrides(cfg: Any, args: argparse.Namespace) -> Any:
    """``cfg`` with the command line's overrides applied (type-checked again): ``--n-envs`` in
    ``[env]``, ``--total-timesteps`` and ``--seed`` in ``[ppo]``."""
    budget: dict[str, Any] = {}
    if args.total_timesteps is not None:
        budget["total_timesteps"] = args.total_timesteps
    if args.seed is not None:
        budget["seed"] = args.seed
    env = {} if args.n_envs is None else {"n_envs": args.n_envs}
    return dataclasses.replace(
        cfg,
        env=dataclasses.replace(cfg.env, **env),
        ppo=dataclasses.replace(cfg.ppo, **budget),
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


def has_progress_bar() -> bool:
    """Whether SB3's progress bar can be drawn (it needs ``rich`` and ``tqdm``)."""
    try:
        import rich  # noqa: F401
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return True


def tensorboard_dir(arg: str | None, name: str) -> str | None:
    """The run's TensorBoard folder (``arg`` or ``runs/``, then ``name``); ``None`` without
    TensorBoard."""
    try:
        import tensorboard  # noqa: F401
    except ImportError:
        return None
    return str(Path(arg or "runs") / name)
