"""What zero actions do in ``replace`` mode below the payload force: figure-8, seed 0, each role
alone in its single-agent env at each level below ``payload_force``, every action zeros. Prints
when each episode ended and why, and its x_e RMSE (the figures of the README's learned follower
flying its whole acceleration command)::

    .venv/bin/python benchmarks/zero_actions.py
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import tandemlift  # noqa: F401  (registers the env ids)
from tandemlift.roles import ENV_IDS, ROLES

LEVELS = ("acceleration", "ctbr", "rotor_thrusts")


def fly(role: str, level: str, scenario: str = "figure8", seed: int = 0) -> dict:
    """The core's metrics of one episode of zeros."""
    env = gym.make(
        ENV_IDS[role],
        scenario=scenario,
        action_level=level,
        action_mode="replace",
        record_trace=True,  # the metrics are computed from the trace
    )
    try:
        env.reset(seed=seed)
        zeros = np.zeros(env.action_space.shape, np.float32)
        while True:
            _, _, terminated, truncated, _ = env.step(zeros)
            if terminated or truncated:
                return env.unwrapped.core.metrics(0)
    finally:
        env.close()


def main() -> None:
    for role in ROLES:
        for level in LEVELS:
            m = fly(role, level)
            why = m.get("failure") or "flew to the end"
            print(
                f"{role:8s} {level:13s} {m['duration']:6.1f} s, x_e {m['rmse']['x_e']:.2f} m: {why}"
            )


if __name__ == "__main__":
    main()
