"""Gymnasium and Stable-Baselines3 environments on TandemLift's native, vectorised Rust core.

Two ids are registered on ``import tandemlift``:

* ``TandemLift/Leader-v0``: the agent flies the leader; the follower runs the paper's baseline.
* ``TandemLift/Follower-v0``: the agent flies the follower; the leader runs the baseline.

``gym.make(id, **kw)`` gives a :class:`TandemLiftEnv`; ``gym.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point", **kw)`` gives a :class:`TandemLiftVectorEnv` whose batch
step is one call into Rust; :func:`make_sb3_vec_env` gives an SB3 ``VecEnv``
(:class:`tandemlift.envs.sb3.TandemLiftSB3VecEnv`) over the same batch. The classes' docstrings
describe actions, observations, rewards, episode ends and keywords in Gymnasium's sections;
:func:`baseline_policy` flies the paper's controller through any of them.

Modules: :mod:`~tandemlift.envs.single`, :mod:`~tandemlift.envs.vector` and
:mod:`~tandemlift.envs.sb3` (the only one importing stable-baselines3, and so PyTorch; this
package does not import it) hold the classes, :mod:`~tandemlift.envs.baseline` the baseline
policy, :mod:`~tandemlift.envs.endings` the codes of ``info["end_reason"]``; ``_keywords``
(the keyword table and observation layout of the Rust core), ``_batch`` (the native batch, the
checks Rust cannot make, pickling by arguments), ``_docs`` (the generated docstrings) and
``_registration`` (ids, registration, the SB3 factory) are shared by them.

Every env info holds the same keys at every step, numbers only (``end_reason`` is a code of
:data:`END_REASONS`), and every env pickles as the arguments it was built with.

Both UAVs learned: :mod:`~tandemlift.envs.team` holds the two-agent envs, a PettingZoo
``ParallelEnv`` (:class:`~tandemlift.envs.team.TeamParallelEnv`) and a native vector env for
multi-agent trainers (:class:`~tandemlift.envs.team.TeamVectorEnv`); they need PettingZoo
(``pip install tandemlift[team]``) and are imported on first use.
"""

from __future__ import annotations

from tandemlift.envs._registration import ROLES, make_sb3_vec_env, register_envs
from tandemlift.envs.baseline import BaselineAction, baseline_policy
from tandemlift.envs.endings import END_REASONS, end_reason
from tandemlift.envs.single import TandemLiftEnv
from tandemlift.envs.vector import TandemLiftVectorEnv

__all__ = [
    "END_REASONS",
    "ROLES",
    "BaselineAction",
    "TeamParallelEnv",
    "TeamVectorEnv",
    "TandemLiftEnv",
    "TandemLiftVectorEnv",
    "baseline_policy",
    "end_reason",
    "make_sb3_vec_env",
    "register_envs",
]

register_envs()


def __getattr__(name: str):
    # The team envs need PettingZoo (the optional extra tandemlift[team]): imported when used.
    if name in ("TeamParallelEnv", "TeamVectorEnv"):
        from tandemlift.envs import team

        return getattr(team, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
