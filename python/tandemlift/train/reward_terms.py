"""The ``[reward]`` terms (:class:`tandemlift.train.config.RewardConfig`) from the ground truth.

Both trainers add them to the env's rewards: :mod:`tandemlift.train.ppo` to its one agent's,
:mod:`tandemlift.train.team_env` to both agents'. The state is a batch's ``NativeVecEnv.states`` row
(leader's privileged observation first, in its observation layout), which a trainer may read and
a policy never sees.
"""

from __future__ import annotations

import numpy as np

import tandemlift
from tandemlift.train.config import RewardConfig


def state_index(name: str) -> int:
    """Index of a leader observation component in a global state row (the leader's
    privileged observation comes first, in the layout of its observation)."""
    layout = tandemlift._core.observation_layout("leader")
    return [c["name"] for c in layout].index(name)


class RewardTerms:
    """The terms of one ``[reward]`` table, added to rewards from (N, state_dim) states."""

    def __init__(self, cfg: RewardConfig) -> None:
        self.cfg = cfg
        self._w = state_index("w_hat")
        self._w_r = state_index("w_r")
        self._v_r = state_index("v_r")
        self._y_e = state_index("y_e")
        self._sin_th = state_index("sin_theta_e")

    def add(self, rewards: np.ndarray, state: np.ndarray) -> np.ndarray:
        """``rewards`` (N,) float64 plus every term that is on, from ``state`` at the step's
        end; a new array (``rewards`` itself when every term is off)."""
        r = self.cfg
        out = rewards
        if r.yaw_rate_weight:
            err = state[:, self._w].astype(np.float64) - state[:, self._w_r]
            out = out + r.yaw_rate_weight * np.exp(-(err**2) / r.yaw_rate_width**2)
        if r.eta2_weight:
            x = state.astype(np.float64)
            w_d = x[:, self._w_r] + x[:, self._v_r] * r.eta2_k2 * x[:, self._y_e]
            eta2 = w_d + r.eta2_k3 * x[:, self._sin_th] - x[:, self._w]
            out = out + r.eta2_weight * np.exp(-(eta2**2) / r.eta2_width**2)
        return out
