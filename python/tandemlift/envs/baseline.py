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
    pass them to ``env.step`` unchanged."""
    single = isinstance(getattr(env, "unwrapped", env), TandemLiftEnv)

    def policy(obs: Any = None) -> BaselineAction:
        a = np.asarray(native_batch(env).core.baseline_actions(), np.float32)
        return (a[0] if single else a).view(BaselineAction)

    return policy
