"""What the team env's default action mode buys a new user: figure-8, seed 0, both agents acting
with zeros or with uniform random actions, in ``replace`` and in ``residual`` mode. Prints when
each episode ended and why (the figures of the README's "Default action modes")::

    .venv/bin/python benchmarks/team_default_modes.py
"""

from __future__ import annotations

import numpy as np

from tandemlift import end_reason
from tandemlift.envs import TeamParallelEnv


def fly(mode: str, policy: str, seed: int = 0) -> tuple[float, str]:
    env = TeamParallelEnv(scenario="figure8", leader_action_mode=mode, follower_action_mode=mode)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    t, code = 0.0, 0
    while env.agents:
        shape = (2,)
        actions = {
            a: (rng.uniform(-1, 1, shape) if policy == "random" else np.zeros(shape)).astype(
                np.float32
            )
            for a in env.agents
        }
        _, _, _, _, infos = env.step(actions)
        info = infos["leader"]
        t, code = info["t"], info["end_reason"]
    env.close()
    return t, end_reason(code)


def main() -> None:
    for mode in ("replace", "residual"):
        for policy in ("zeros", "random"):
            t, why = fly(mode, policy)
            print(f"{mode:8s} {policy:6s} ended at t = {t:6.1f} s: {why}")


if __name__ == "__main__":
    main()
