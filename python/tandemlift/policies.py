"""Policy pairs for the two-agent env: each UAV flown by the baseline or by a policy folder.

A team policy folder (``train/policies/team/``, written by ``train/train_team.py``) holds one
ordinary policy folder per role, ``leader/`` and ``follower/``, in the pickle-free format of
:mod:`tandemlift.policy_files` (``training.json``, ``policy.pth``, ``normalization.json``): each
actor loads exactly as a single-agent policy does (:func:`tandemlift.policy_files.load_trained`),
so a co-trained actor can also fly with the baseline partner, and a separately trained
single-agent policy can fly in the team env.

    pair = load_pair("train/policies/team")                      # both co-trained actors
    pair = load_pair(leader="train/policies/leader", follower="baseline")
    pair.env_kwargs()   # the TeamVectorEnv keywords the pair needs (action modes, repeat)
    pair.act(obs)       # {agent: (N, 2) actions} for the learned agents

Nothing here unpickles a file, and nothing passes between the two actors: each maps its own
observation (N, dim) to its own action.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tandemlift import policy_files

AGENTS = ("leader", "follower")
BASELINE = "baseline"


@dataclass
class Pair:
    """Who flies each UAV: ``None`` for the baseline, else the role's
    :class:`policy_files.Policy`."""

    name: str
    policies: dict[str, policy_files.Policy | None]
    sources: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._acts: dict[str, Callable[[np.ndarray], np.ndarray]] = {
            a: p.make_act(None) for a, p in self.policies.items() if p is not None
        }

    @property
    def learned(self) -> list[str]:
        """The agents flown by a policy (not the baseline)."""
        return [a for a in AGENTS if self.policies.get(a) is not None]

    def baseline_flags(self) -> dict[str, bool]:
        return {a: self.policies.get(a) is None for a in AGENTS}

    def env_kwargs(self) -> dict[str, Any]:
        """The team-env keywords the learned agents were trained with: each one's action mode
        and the action repeat (which must agree between the two)."""
        out: dict[str, Any] = {}
        repeats = set()
        for a in self.learned:
            settings = self.policies[a].env_kwargs
            out[f"{a}_action_mode"] = settings.get("action_mode", "replace")
            if settings.get("privileged"):
                raise ValueError(f"{self.sources[a]}: a privileged policy cannot fly in a team")
            repeats.add(settings.get("action_repeat", 5))
        if len(repeats) > 1:
            raise ValueError(f"{self.name}: the two policies use action_repeat {sorted(repeats)}")
        if repeats:
            out["action_repeat"] = repeats.pop()
        return out

    def act(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Each learned agent's deterministic action for its own (N, dim) observations (one
        batched forward pass per agent)."""
        out = {}
        for a, f in self._acts.items():
            x = np.asarray(obs[a], np.float32)
            out[a] = np.asarray(f(x), np.float32).reshape(x.shape[0], 2)
        return out


def load_role(source: str | Path, role: str) -> policy_files.Policy | None:
    """``"baseline"`` (None) or a policy folder for ``role`` (:func:`policy_files.load_trained`)."""
    if str(source) == BASELINE:
        return None
    return policy_files.load_trained(Path(source), role)


def load_pair(
    team: str | Path | None = None,
    *,
    leader: str | Path | None = None,
    follower: str | Path | None = None,
    name: str | None = None,
) -> Pair:
    """A pair from a team folder (its ``leader/`` and ``follower/``) and/or one source per role
    (``"baseline"`` or a policy folder; a role given neither way is the baseline)."""
    sources: dict[str, str] = {}
    for a, given in (("leader", leader), ("follower", follower)):
        if given is not None:
            sources[a] = str(given)
        elif team is not None:
            sources[a] = str(Path(team) / a)
        else:
            sources[a] = BASELINE
    policies = {a: load_role(sources[a], a) for a in AGENTS}
    if name is None:
        name = "+".join(
            BASELINE if sources[a] == BASELINE else Path(sources[a]).name for a in AGENTS
        )
    return Pair(name, policies, sources)
