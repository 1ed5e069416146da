"""Outside libraries run the TandemLift envs as they find them, with no env-side shim:

- TorchRL's multi-agent PPO recipe (``PettingZooWrapper``, a collector, one ``ClipPPOLoss`` per
  agent group with a critic on the global state: MAPPO) on ``TeamParallelEnv``, through episode
  ends and the collector's autoresets;
- the PettingZoo documentation's SuperSuit recipe (``pettingzoo_env_to_vec_env_v1`` and
  ``concat_vec_envs_v1``, which clones the env with cloudpickle) into a Stable-Baselines3 PPO;
- ``gymnasium.vector.AsyncVectorEnv`` over four single-agent envs shipped to subprocesses.

Frame counts are tiny: these check that the pieces fit, not that anything learns.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import supersuit as ss
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from tensordict.nn import TensorDictModule, TensorDictSequential
from tensordict.nn.distributions import NormalParamExtractor
from torch import nn
from torchrl.collectors import Collector
from torchrl.data.replay_buffers import ReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.data.replay_buffers.storages import LazyTensorStorage
from torchrl.envs import PettingZooWrapper, RewardSum, TransformedEnv, check_env_specs
from torchrl.modules import MultiAgentMLP, ProbabilisticActor, TanhNormal
from torchrl.objectives import ClipPPOLoss, ValueEstimators

from tandemlift import END_REASONS, end_reason
from tandemlift.envs import TandemLiftVectorEnv, TeamParallelEnv

#: One-second episodes of 20 steps: every run below crosses several episode ends.
EPISODE = dict(scenario="figure8", max_episode_seconds=1.0)
TIME_LIMIT = next(r["code"] for r in END_REASONS if r["name"] == "time_limit")


class _StateCritic(nn.Module):
    """A group's value from the global state, shaped (..., 1 agent, 1) like its rewards."""

    def __init__(self, state_dim: int):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(state_dim, 32), nn.Tanh(), nn.Linear(32, 1))

    def forward(self, state: torch.Tensor) -> torch.Tensor:
        return self.net(state).unsqueeze(-2)


def test_torchrl_mappo_recipe_runs_through_episode_ends_with_autoreset():
    torch.manual_seed(0)
    base = PettingZooWrapper(TeamParallelEnv(**EPISODE), return_state=True, device="cpu", seed=0)
    groups = base.group_map
    assert groups == {"leader": ["leader"], "follower": ["follower"]}
    env = TransformedEnv(
        base,
        RewardSum(in_keys=base.reward_keys, out_keys=[(g, "episode_reward") for g in groups]),
    )
    check_env_specs(env)
    actors, losses = [], []
    for g, agents in groups.items():
        spec = env.full_action_spec[g, "action"]
        net = nn.Sequential(
            MultiAgentMLP(
                n_agent_inputs=env.observation_spec[g, "observation"].shape[-1],
                n_agent_outputs=2 * spec.shape[-1],
                n_agents=len(agents),
                centralised=False,
                share_params=True,
                depth=2,
                num_cells=32,
                activation_class=nn.Tanh,
            ),
            NormalParamExtractor(),
        )
        actor = ProbabilisticActor(
            module=TensorDictModule(
                net, in_keys=[(g, "observation")], out_keys=[(g, "loc"), (g, "scale")]
            ),
            spec=spec,
            in_keys=[(g, "loc"), (g, "scale")],
            out_keys=[(g, "action")],
            distribution_class=TanhNormal,
            distribution_kwargs={"low": spec.space.low, "high": spec.space.high},
            return_log_prob=True,
        )
        critic = TensorDictModule(
            _StateCritic(env.observation_spec["state"].shape[-1]),
            in_keys=["state"],
            out_keys=[(g, "state_value")],
        )
        loss = ClipPPOLoss(actor_network=actor, critic_network=critic, entropy_coeff=1e-3)
        loss.set_keys(
            reward=(g, "reward"),
            action=(g, "action"),
            value=(g, "state_value"),
            done=(g, "done"),
            terminated=(g, "terminated"),
            sample_log_prob=(g, "action_log_prob"),
        )
        loss.make_value_estimator(ValueEstimators.GAE, gamma=0.99, lmbda=0.95)
        actors.append(actor)
        losses.append(loss)
    params = [p for loss in losses for p in loss.parameters()]
    before = [p.detach().clone() for p in params]
    optimiser = torch.optim.Adam(params, 3e-4)
    frames = 50
    collector = Collector(
        env, TensorDictSequential(*actors), frames_per_batch=frames, total_frames=2 * frames
    )
    ends = 0
    for batch in collector:
        done = batch["next", "done"].reshape(-1)
        ends += int(done.sum())
        # Every info key is a tensor at every step; the end reason is the time limit exactly
        # where an episode ended, and the collector's autoreset starts the next one at t = 0.
        for g in groups:
            code = batch["next", g, "info", "end_reason"].reshape(-1)
            assert (code[done] == TIME_LIMIT).all() and (code[~done] == 0).all()
        after_end = torch.nonzero(done[:-1]).reshape(-1) + 1
        assert (batch["leader", "info", "t"].reshape(-1)[after_end] == 0).all()
        with torch.no_grad():
            for loss in losses:
                loss.value_estimator(
                    batch,
                    params=loss.critic_network_params,
                    target_params=loss.target_critic_network_params,
                )
        buffer = ReplayBuffer(
            storage=LazyTensorStorage(frames),
            sampler=SamplerWithoutReplacement(),
            batch_size=frames // 2,
        )
        buffer.extend(batch.reshape(-1))
        for _ in range(2):
            minibatch = buffer.sample()
            total = 0
            for loss in losses:
                out = loss(minibatch)
                total = total + out["loss_objective"] + out["loss_critic"] + out["loss_entropy"]
            assert torch.isfinite(total)
            optimiser.zero_grad()
            total.backward()
            optimiser.step()
        collector.update_policy_weights_()
    collector.shutdown()
    assert ends >= 4, ends
    assert any(not torch.equal(a, b) for a, b in zip(before, params, strict=True))


class _Episodes(BaseCallback):
    """Counts ended episodes and checks that every info SB3 sees holds the env's numbers."""

    def __init__(self):
        super().__init__()
        self.ended = 0

    def _on_step(self) -> bool:
        for info, done in zip(self.locals["infos"], self.locals["dones"], strict=True):
            assert isinstance(info["end_reason"], int) and isinstance(info["t"], float)
            if done:
                # SuperSuit resets an ended env in the same step and lays the reset's info over
                # the ending step's (same keys): what is left of the end is its last observation.
                assert "terminal_observation" in info and info["t"] == 0.0
        self.ended += int(np.sum(self.locals["dones"]))
        return True


def test_supersuit_sb3_recipe_learns_a_few_hundred_steps():
    env = TeamParallelEnv(**EPISODE)
    # The leader observes 24 numbers and the follower 15: SuperSuit's parameter sharing needs
    # one observation space, which its own padding wrapper gives.
    env = ss.pad_observations_v0(env)
    env = ss.pettingzoo_env_to_vec_env_v1(env)
    env = ss.concat_vec_envs_v1(env, 2, num_cpus=0, base_class="stable_baselines3")
    assert env.num_envs == 4  # two cloned team envs, two agents each
    clones = [v.par_env.unwrapped for v in env.venv.vec_envs]
    assert clones[0] is not clones[1] and clones[0].core is not clones[1].core
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, n_epochs=1, verbose=0)
    episodes = _Episodes()
    model.learn(total_timesteps=256, callback=episodes)
    assert model.num_timesteps >= 256
    assert episodes.ended >= 4, episodes.ended
    env.close()


def test_async_vector_env_of_four_shipped_single_agent_envs_steps():
    # Each sub-env is an env object built here and shipped to its subprocess (spawned, so the
    # env really travels through cloudpickle), where it is rebuilt from its arguments. The
    # functions are lambdas, pickled by value: a spawned worker imports only what the env
    # needs, not this test module.
    kw = dict(scenario="S", max_episode_seconds=0.5)
    made = [gym.make("TandemLift/Follower-v0", **kw) for _ in range(4)]
    vec = gym.vector.AsyncVectorEnv([lambda e=e: e for e in made], context="spawn")
    native = TandemLiftVectorEnv(4, "follower", **kw)
    try:
        obs, infos = vec.reset(seed=3)
        nobs, _ = native.reset(seed=3)
        assert obs.tobytes() == nobs.tobytes()
        rng = np.random.default_rng(0)
        ended = 0
        for k in range(14):
            actions = rng.uniform(-1, 1, (4, 2)).astype(np.float32)
            obs, rewards, term, trunc, infos = vec.step(actions)
            nobs, nrewards, nterm, ntrunc, ninfos = native.step(actions)
            # Sub-env i is a single env seeded 3 + i, as in the native batch, autoreset too.
            assert obs.tobytes() == nobs.tobytes(), k
            assert np.array_equal(rewards, nrewards) and np.array_equal(trunc, ntrunc)
            assert np.array_equal(infos["end_reason"], ninfos["end_reason"])
            assert infos["end_reason"].dtype.kind == "i"
            ended += int((term | trunc).sum())
        assert ended == 4
        assert [end_reason(c) for c in ninfos["end_reason"]] == ["running"] * 4
    finally:
        vec.close()
        native.close()
