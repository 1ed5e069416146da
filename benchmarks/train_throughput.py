"""Training agent-steps/s against env-only agent-steps/s of the same config, same run, alternating.

For a single-agent PPO config (``python -m tandemlift.train.ppo``) and a team MAPPO config
(``python -m tandemlift.train.team``), each round measures, one after the other:

* env-only: the vector env the trainer builds (``tandemlift.train.ppo.make_env``, i.e. the native
  batch under ``VecMonitor`` and ``VecNormalize``; ``tandemlift.train.team_env.TeamSkrlEnv``),
  same config and ``n_envs``, stepped with uniform random actions in [-1, 1];
* trained: a short real run of the trainer's own ``train()`` (rollouts, updates, callbacks and
  curve), rounded up to whole updates, into a temporary folder; its rate is the run's recorded
  ``total_timesteps`` over its recorded ``wall_seconds`` (the training loop; the export and the
  saved-policy check after it are not counted).

A team step moves both agents: two agent-steps. The ratio trained / env-only is given per round
and as the median over rounds; on a shared machine the ratio of the same round is steadier than
either rate. With ``--before-threads K`` every round also trains each config with K PyTorch
threads (e.g. the machine's default, 2 on 2 cores), to compare the trainers' thread setting
against it in the same run.
Run: ``python benchmarks/train_throughput.py [--rounds 3] [--steps 16384] [--ppo-config
train/configs/follower.toml] [--team-config train/configs/team/team.toml] [--before-threads K]``.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import json
import shlex
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from tandemlift.train import ppo, team
from tandemlift.train.arguments import parse_run_arguments, run_parser
from tandemlift.train.run_record import versions

ROOT = Path(__file__).resolve().parent.parent


def whole_updates(steps: int, n_envs: int, n_steps: int) -> int:
    """``steps`` rounded up to whole rollouts of ``n_envs`` x ``n_steps`` (at least one)."""
    per = n_envs * n_steps
    return max(-(-steps // per), 1) * per


def env_rate(step: Callable[[], None], steps_per_call: int, agent_steps: int) -> float:
    """Agent-steps/s of ``step`` (``steps_per_call`` agent-steps each) over ``agent_steps``."""
    calls = max(agent_steps // steps_per_call, 1)
    start = time.perf_counter()
    for _ in range(calls):
        step()
    return calls * steps_per_call / (time.perf_counter() - start)


def ppo_env_only(cfg, agent_steps: int) -> float:
    env = ppo.make_env(cfg)
    env.reset()
    rng = np.random.default_rng(0)
    shape = (env.num_envs, *env.action_space.shape)
    actions = [rng.uniform(-1, 1, shape).astype(np.float32) for _ in range(64)]
    k = iter(range(1 << 62))

    def step() -> None:
        env.step(actions[next(k) % 64])

    try:
        return env_rate(step, env.num_envs, agent_steps)
    finally:
        env.close()


def team_env_only(cfg, agent_steps: int) -> float:
    from tandemlift.train.team_env import TeamSkrlEnv

    env = TeamSkrlEnv(cfg)
    env.reset()
    gen = torch.Generator().manual_seed(0)
    n = env.num_envs
    shapes = {a: (n, *s.shape) for a, s in env.action_spaces.items()}
    actions = [
        {a: torch.rand(s, generator=gen) * 2 - 1 for a, s in shapes.items()} for _ in range(64)
    ]
    k = iter(range(1 << 62))

    def step() -> None:
        env.step(actions[next(k) % 64])
        env.state()

    try:
        return env_rate(step, 2 * n, agent_steps)
    finally:
        env.close()


def trained(module, cfg_path: str, steps: int, threads: int | None) -> float:
    """Agent-steps/s of a run of ``module``'s ``train()`` on ``cfg_path`` for ``steps``
    agent-steps (whole updates); ``threads`` overrides the trainer's PyTorch thread count."""
    with tempfile.TemporaryDirectory(prefix="train_throughput_") as tmp:
        argv = [cfg_path, "--out", f"{tmp}/policy", "--tensorboard", f"{tmp}/runs"]
        argv.append("--no-progress")
        parser = run_parser(module.MODULE, module.__doc__, "config")
        args, cfg = parse_run_arguments(parser, argv, module.effective_config)
        agents = 2 if module is team else 1
        budget = whole_updates(steps // agents, cfg.env.n_envs, cfg.ppo.n_steps)
        cfg = dataclasses.replace(cfg, ppo=dataclasses.replace(cfg.ppo, total_timesteps=budget))
        saved = ppo.TORCH_THREADS
        if threads is not None:
            if module is team:
                cfg = dataclasses.replace(
                    cfg, mappo=dataclasses.replace(cfg.mappo, torch_threads=threads)
                )
            else:
                ppo.TORCH_THREADS = threads
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                out = module.train(args, cfg, "benchmark")
        finally:
            ppo.TORCH_THREADS = saved
        record = out / "leader" / "training.json" if module is team else out / "training.json"
        rec = json.loads(record.read_text())
        return agents * rec["total_timesteps"] / rec["wall_seconds"]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--steps", type=int, default=16384, help="agent-steps per measurement")
    p.add_argument("--ppo-config", default=str(ROOT / "train/configs/follower.toml"))
    p.add_argument("--team-config", default=str(ROOT / "train/configs/team/team.toml"))
    p.add_argument(
        "--before-threads",
        type=int,
        default=None,
        metavar="K",
        help="also train with K PyTorch threads each round (the comparison)",
    )
    args = p.parse_args(argv)
    if args.rounds < 1 or args.steps < 1:
        p.error("--rounds and --steps must be positive")
    print("command:", shlex.join([Path(sys.argv[0]).name, *(argv or sys.argv[1:])]))
    print("versions:", json.dumps(versions("stable_baselines3", "skrl")))
    print(f"torch default threads: {torch.get_num_threads()}")
    setups = [
        ("ppo", ppo, args.ppo_config, ppo_env_only),
        ("team", team, args.team_config, team_env_only),
    ]
    arms = ["env", "trained"] + (["before"] if args.before_threads is not None else [])
    rates: dict[str, dict[str, list[float]]] = {name: {a: [] for a in arms} for name, *_ in setups}
    for r in range(args.rounds):
        for name, module, path, env_only in setups:
            cfg = module.effective_config(
                argparse.Namespace(config=path, total_timesteps=None, n_envs=None, seed=None)
            )
            got = rates[name]
            agents = 2 if module is team else 1
            # Env-only steps as many agent-steps as the training run (whole updates).
            env_steps = agents * whole_updates(
                args.steps // agents, cfg.env.n_envs, cfg.ppo.n_steps
            )
            # The order of the arms flips every round, so a drift in load hits both alike.
            order = arms if r % 2 == 0 else arms[::-1]
            for arm in order:
                if arm == "env":
                    got[arm].append(env_only(cfg, env_steps))
                elif arm == "trained":
                    got[arm].append(trained(module, path, args.steps, None))
                else:
                    got[arm].append(trained(module, path, args.steps, args.before_threads))
            line = f"round {r + 1} {name:4}: env-only {got['env'][-1]:7.0f}  trained "
            line += f"{got['trained'][-1]:7.0f}  ratio {got['trained'][-1] / got['env'][-1]:.2f}"
            if "before" in got:
                line += f"  | {args.before_threads} threads {got['before'][-1]:7.0f}"
                line += f" ratio {got['before'][-1] / got['env'][-1]:.2f}"
            print(line + "  (agent-steps/s)", flush=True)
    print("medians over rounds (agent-steps/s):")
    for name, got in rates.items():
        ratios = [t / e for t, e in zip(got["trained"], got["env"], strict=True)]
        line = f"  {name:4}: env-only {statistics.median(got['env']):7.0f}  trained "
        line += f"{statistics.median(got['trained']):7.0f}  ratio {statistics.median(ratios):.2f}"
        if "before" in got:
            before = [b / e for b, e in zip(got["before"], got["env"], strict=True)]
            line += f"  | {args.before_threads} threads {statistics.median(got['before']):7.0f}"
            line += f" ratio {statistics.median(before):.2f}"
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
