"""The team env's learned message channel (``message_size``): off it changes nothing, on a
message reaches the other agent over the World's link exactly ``latency`` late, losses repeat per
seed, and nothing else passes between the agents."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from tandemlift import TandemLiftError
from tandemlift import policy_files as pf
from tandemlift.envs import TeamParallelEnv, TeamVectorEnv

ROOT = Path(__file__).resolve().parents[1]
LEADER, FOLLOWER = 24, 15


def linked(tmp_path: Path, latency: float = 0.0, drop: float = 0.0) -> str:
    """figure8 over a link of ``latency`` [s] and loss ``drop``."""
    path = tmp_path / f"figure8_link_{latency}_{drop}.toml"
    path.write_text(
        f'extends = "figure8"\n\n[link]\nenabled = true\nlatency = {latency!r}\n'
        f"drop_probability = {drop!r}\n"
    )
    return str(path)


def flight(k: int) -> dict[str, np.ndarray]:
    """Varied flight actions of step ``k``."""
    a = np.sin(0.37 * (np.arange(4, dtype=np.float32) + 3 * k)).astype(np.float32)
    return {"leader": a[:2], "follower": a[2:]}


def test_off_the_spaces_and_every_trajectory_are_todays(tmp_path):
    # message_size=0, with or without a link, is the team env as it was: same spaces, and the
    # same observations, rewards and states step for step.
    kw = dict(max_episode_seconds=1.0)
    plain = TeamVectorEnv(2, scenario="figure8", **kw)
    off = TeamVectorEnv(2, scenario=linked(tmp_path, 0.05, 0.3), message_size=0, **kw)
    assert off.observation_spaces == plain.observation_spaces
    assert off.action_spaces == plain.action_spaces
    assert off.state_space == plain.state_space
    assert off.observation_spaces["leader"].shape == (LEADER,)
    outs = []
    for env in (plain, off):
        obs, _ = env.reset(seed=4)
        rows = [obs["leader"].tobytes() + obs["follower"].tobytes()]
        for k in range(12):
            a = {r: np.tile(v, (2, 1)) for r, v in flight(k).items()}
            obs, rew, *_ = env.step(a)
            rows.append(
                obs["leader"].tobytes()
                + obs["follower"].tobytes()
                + rew["leader"].tobytes()
                + env.state().tobytes()
            )
        outs.append(rows)
    assert outs[0] == outs[1]


def _episode(task: str, steps: int, at: int, new_reference: bool, new_message: bool):
    """The follower's observations of a replace-mode team (one outer period per step) whose
    leader, from step ``at``, may follow a new reference and may send another message."""
    env = TeamParallelEnv(
        scenario=task,
        message_size=2,
        action_repeat=1,
        leader_action_mode="replace",
        follower_action_mode="replace",
        max_episode_seconds=2.0,
    )
    env.reset(seed=2)
    seen = []
    for k in range(steps):
        if new_reference and k == at:
            env.schedule_leader_reference([(-6.0, 8.0)], [6.0])
        message = [0.7, -0.3] if new_message and k >= at else [0.1, 0.2]
        a = flight(k)
        obs, *_ = env.step(
            {
                "leader": np.concatenate([a["leader"], message]).astype(np.float32),
                "follower": np.concatenate([a["follower"], [0.0, 0.0]]).astype(np.float32),
            }
        )
        seen.append(obs["follower"])
    return np.array(seen)


def test_the_follower_hears_of_the_leader_only_through_its_messages_latency_late(tmp_path):
    task = linked(tmp_path, latency=0.05)  # 5 outer periods, 5 steps here
    at, steps, delay = 10, 22, 5
    same = _episode(task, steps, at, False, False)
    # A new leader reference with the same commands and the same messages: nothing reaches the
    # follower at all.
    blind = _episode(task, steps, at, True, False)
    assert same.tobytes() == blind.tobytes()
    # A new message: it arrives exactly `delay` steps later, not before, and only in the message
    # components (the message has no physical effect); its age is the latency.
    told = _episode(task, steps, at, True, True)
    assert told[:, :FOLLOWER].tobytes() == same[:, :FOLLOWER].tobytes()
    assert told[: at + delay].tobytes() == same[: at + delay].tobytes()
    np.testing.assert_array_equal(
        told[at + delay :, FOLLOWER:], np.float32([[0.7, -0.3, 0.05]] * 7)
    )
    np.testing.assert_array_equal(same[at + delay :, FOLLOWER:], np.float32([[0.1, 0.2, 0.05]] * 7))
    # Before the first message arrived: zeros and the age's cap.
    np.testing.assert_array_equal(same[delay - 1, FOLLOWER:], [0.0, 0.0, 1.0])


def test_losses_repeat_per_seed_and_the_log_keeps_what_each_packet_carried(tmp_path):
    # The link's log is kept with the trace (an env that records none keeps no log).
    env = TeamVectorEnv(1, scenario=linked(tmp_path, 0.02, 0.4), message_size=1, record_trace=True)
    assert env.observation_spaces["follower"].shape == (FOLLOWER + 2,)
    assert env.action_spaces["leader"].shape == (3,)

    def log(seed: int):
        env.reset(seed=seed)
        for k in range(30):
            m = np.float32(np.sin(0.1 * k))
            env.step(
                {
                    "leader": np.array([[0.0, 0.0, m]], np.float32),
                    "follower": np.zeros((1, 3), np.float32),
                }
            )
        return env.link(0)

    a, b, c = log(3), log(3), log(4)
    assert a["delivered_period"].tolist() == b["delivered_period"].tolist()
    assert a["delivered_period"].tolist() != c["delivered_period"].tolist()
    lost = int((a["delivered_period"] < 0).sum())
    assert 0 < lost < len(a["from"])
    # 5 outer periods a step: the leader's packet of period 12 carried its message of step 2.
    i = next(
        j
        for j, (f, s) in enumerate(zip(a["from"], a["sent_period"], strict=True))
        if f == 0 and s == 12
    )
    assert a["channel"][i] == [float(np.float32(np.sin(0.2)))]


@pytest.mark.parametrize(
    ("value", "error", "match"),
    [
        (-1, Exception, "non-negative"),
        (17, Exception, r"\[0, 16\]"),
        (10**30, Exception, "message_size"),
        (2.5, TypeError, "an int"),
        ("2", TypeError, "an int"),
        (True, TypeError, "an int"),
    ],
)
def test_a_bad_message_size_is_a_clear_error(tmp_path, value, error, match):
    with pytest.raises(error, match=match):
        TeamVectorEnv(1, scenario=linked(tmp_path), message_size=value)


def test_a_channel_without_a_link_is_refused():
    with pytest.raises(TandemLiftError, match=r"\[link\] enabled = true"):
        TeamVectorEnv(1, scenario="noise2", message_size=2)


def test_pettingzoo_api_with_a_channel_and_the_state_without_messages(tmp_path):
    env = TeamParallelEnv(scenario=linked(tmp_path, 0.03, 0.2), message_size=3)
    parallel_api_test(env, num_cycles=30)
    assert env.state_space.shape == (39,)
    assert env.observation_space("leader").shape == (LEADER + 4,)
    names = [c["name"] for c in env.agent_specs["leader"]["observation"]]
    assert names[LEADER:] == ["message_0", "message_1", "message_2", "message_age"]


def test_the_shipped_channel_team_loads_with_its_message():
    for role, n in (("leader", LEADER), ("follower", FOLLOWER)):
        folder = ROOT / "train/policies/team_channel" / role
        policy = pf.load_trained(folder, role)
        assert policy.env_kwargs["message_size"] == 2
        act = policy.make_act(None)
        out = act(np.zeros(n + 3, np.float32))
        assert out.shape == (4,) and np.all(np.abs(out) <= 1.0)
