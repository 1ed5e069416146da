"""The paper's baseline controller as a policy of any TandemLift env."""

from __future__ import annotations

from typing import Any

import numpy as np

from tandemlift.envs._batch import BaselineAction, native_batch
from tandemlift.envs.single import TandemLiftEnv

__all__ = ["BaselineAction", "baseline_policy"]


def baseline_policy(env: Any):
    """The paper's controller as a policy of ``env`` (a TandemLift env, vector env or SB3 vec
    env, possibly wrapped): ``policy(obs) -> action``. The actions are :class:`BaselineAction`
    arrays, which the env executes as the baseline's own force (bit-identical to
    ``_core.BaselineRun``; see "The baseline as a policy" in :class:`TandemLiftEnv`'s docs);
    pass them to ``env.step`` unchanged. For a team env (``TeamParallelEnv``, ``TeamVectorEnv``)
    the policy returns one such action per agent, a dict keyed by agent."""
    target = getattr(env, "unwrapped", env)
    if getattr(target, "possible_agents", None) is not None:
        return _team_policy(target)
    single = isinstance(target, TandemLiftEnv)

    def policy(obs: Any = None) -> BaselineAction:
        a = np.asarray(native_batch(env).core.baseline_actions(), np.float32)
        return (a[0] if single else a).view(BaselineAction)

    return policy


def _team_policy(env: Any):
    """The baseline of both agents of a team env, as a dict of :class:`BaselineAction`."""
    single = getattr(env, "num_envs", None) is None

    def policy(obs: Any = None) -> dict[str, BaselineAction]:
        a = np.asarray(env.core.baseline_actions(), np.float32)
        a = a[0] if single else a
        d = env.action_spaces["leader"].shape[0]
        return {
            "leader": a[..., :d].view(BaselineAction),
            "follower": a[..., d:].view(BaselineAction),
        }

    return policy
