"""The roles registry: the two UAVs an agent can fly, their single-agent env ids, the baseline.

``ROLES`` is the role list (native row order of the team env: leader, then follower),
``ENV_IDS`` maps a role to its Gymnasium id, ``ROLE_OF_ENV_ID`` an id back to its role, and
``BASELINE`` is the name that stands for the paper's controller wherever a policy is named (a
``--policy``, ``--leader`` or ``--follower`` value, a seat, a table row). Nothing here imports
the native core, so any module (the trainers' configs too) can read it.
"""

from __future__ import annotations

#: The roles, in the order of the team env's native rows.
ROLES: tuple[str, str] = ("leader", "follower")
#: Each role's single-agent env id (the agent flies that UAV, the baseline the other).
ENV_IDS: dict[str, str] = {"leader": "TandemLift/Leader-v0", "follower": "TandemLift/Follower-v0"}
#: The role an env id lets the agent fly.
ROLE_OF_ENV_ID: dict[str, str] = {env_id: role for role, env_id in ENV_IDS.items()}
#: The name of the paper's baseline controller as a policy.
BASELINE = "baseline"


def check_role(role: str) -> str:
    """``role`` if it is one of :data:`ROLES`, else a ``ValueError`` naming them."""
    if role not in ROLES:
        raise ValueError(f"unknown role {role!r} (roles: {', '.join(ROLES)})")
    return role
