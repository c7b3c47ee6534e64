import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_ndi.density import MADE
from torchrl_ndi.transforms import (DensityRewardShape, GaussianKernelCritic, OccupancyEntropyReward,
                                    knn_log_distances, ndi_reward)


def _batch(next_states: torch.Tensor) -> TensorDict:
    n = next_states.shape[0]
    return TensorDict(observation=torch.zeros_like(next_states), action=torch.zeros(n, 1),
                      next=TensorDict(observation=next_states, reward=torch.zeros(n, 1),
                                      terminated=torch.zeros(n, 1, dtype=torch.bool), batch_size=[n]),
                      batch_size=[n])


def test_knn_log_distances_give_the_kozachenko_leonenko_entropy_of_a_gaussian():
    g = torch.Generator().manual_seed(0)
    for d, sigma in ((2, 1.0), (5, 0.3)):
        x = sigma * torch.randn(2000, d, generator=g)
        k, m = 5, x.shape[0]
        log_eps = knn_log_distances(x, x, k=k, min_distance=1e-9)  # each row skips itself
        log_volume = (d / 2) * math.log(math.pi) - math.lgamma(d / 2 + 1)
        estimate = d * float(log_eps.mean()) + log_volume + float(torch.digamma(torch.tensor(float(m - 1)))
                                                                  - torch.digamma(torch.tensor(float(k))))
        truth = 0.5 * d * math.log(2 * math.pi * math.e * sigma ** 2)
        assert estimate == pytest.approx(truth, abs=0.05 * d)
    # a query found in the reference skips that one row, not its duplicates
    ref = torch.tensor([[0.0], [0.0], [1.0], [3.0]])
    assert knn_log_distances(torch.tensor([[0.0]]), ref, k=1, min_distance=1e-3).exp().item() == pytest.approx(1e-3)
    assert knn_log_distances(torch.tensor([[0.0]]), ref, k=2, min_distance=1e-3).exp().item() == pytest.approx(1.0)
    with pytest.raises(ValueError, match="more than k"):
        knn_log_distances(torch.zeros(1, 1), ref, k=4, min_distance=1e-3)


def test_expert_spread_occupancy_earns_zero_and_a_collapsed_one_pays():
    g = torch.Generator().manual_seed(1)
    expert = torch.randn(1000, 4, generator=g) * torch.tensor([1.0, 0.1, 5.0, 0.01])
    t = OccupancyEntropyReward(4, weight=1.0, unit=0.5).fit_expert(expert)
    assert float(t.center) == pytest.approx(float(knn_log_distances(
        (expert - expert.mean(0)) / expert.std(0), (expert - expert.mean(0)) / expert.std(0),
        k=5, min_distance=1e-3).median()), abs=1e-5)

    def mean_term(states):
        with t.own_marginals():
            return float(t(_batch(states))["next", "reward"].mean())

    like_expert = mean_term(torch.randn(1000, 4, generator=g) * torch.tensor([1.0, 0.1, 5.0, 0.01]))
    wider = mean_term(torch.randn(1000, 4, generator=g) * torch.tensor([2.0, 0.2, 10.0, 0.02]))
    collapsed = mean_term(torch.randn(1000, 4, generator=g) * torch.tensor([0.1, 0.01, 0.5, 0.001]))
    frozen = mean_term(torch.ones(1000, 4))
    assert abs(like_expert) < 0.15  # the expert's own spread: about 0
    # twice the spread in every coordinate: about D * log 2 nats more entropy, times the unit
    assert wider - like_expert == pytest.approx(0.5 * 4 * math.log(2), rel=0.1)
    assert collapsed - like_expert == pytest.approx(-0.5 * 4 * math.log(10), rel=0.1)
    assert frozen == pytest.approx(0.5 * 4 * (math.log(1e-3) - float(t.center)), rel=1e-4)  # bounded by min_distance
    off = OccupancyEntropyReward(4, weight=0.0).fit_expert(expert)
    assert off(_batch(torch.ones(10, 4)))["next", "reward"].abs().max() == 0  # weight 0 adds exactly 0


def test_replay_buffer_memory_is_the_recent_writes_and_bad_input_is_refused():
    g = torch.Generator().manual_seed(2)
    expert = torch.randn(500, 3, generator=g)
    t = OccupancyEntropyReward(3, memory_size=200).fit_expert(expert)
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(1000), batch_size=64)
    rb.append_transform(t)
    rb.extend(_batch(torch.randn(300, 3, generator=g) * 3.0))  # an old, wide policy
    rb.extend(_batch(torch.randn(200, 3, generator=g) * 0.05))  # the current one has collapsed
    assert t._memory.shape == (200, 3)  # the last 200 states, in expert units
    torch.testing.assert_close(t._memory.std(0), torch.full((3,), 0.05), atol=0.02, rtol=0)
    # the states near the collapsed policy's are crowded: they earn less than the old wide ones
    batch = rb.sample()
    r = batch["next", "reward"].reshape(-1)
    near = batch["next", "observation"].norm(dim=-1) < 0.2
    assert bool(near.any() and (~near).any()) and float(r[near].mean()) < float(r[~near].mean())
    with pytest.raises(ValueError, match="3-dimensional"):
        t(_batch(torch.zeros(10, 4)))
    with pytest.raises(ValueError, match="non-finite"):
        t(_batch(torch.full((10, 3), float("nan"))))
    with pytest.raises(RuntimeError, match="fit_expert"):
        OccupancyEntropyReward(3)(_batch(torch.zeros(10, 3)))
    with pytest.raises(ValueError, match="min_distance"):
        OccupancyEntropyReward(3, min_distance=0.0)


def test_ndi_reward_adds_the_entropy_term_in_the_shapes_units():
    g = torch.Generator().manual_seed(3)
    demos = TensorDict(observation=torch.randn(400, 3, generator=g), action=torch.randn(400, 1, generator=g),
                       batch_size=[400])
    density = MADE(3, 1, hidden_sizes=(8, 8))
    shape = DensityRewardShape.from_demonstrations(density, demos, kind="log_standardized", absorbing="perturbed")
    assert shape.reward_per_nat == pytest.approx(1 / shape.spread)
    robust = DensityRewardShape.from_demonstrations(density, demos, absorbing="perturbed")
    assert robust.reward_per_nat == pytest.approx(0.5 / (1 + math.log(2)) / robust.spread)
    t = ndi_reward(density, GaussianKernelCritic(3), reward_shape=shape, occupancy_entropy=1.0,
                   expert_states=demos["observation"])
    assert [type(x).__name__ for x in t] == ["DensityReward", "MIReward", "OccupancyEntropyReward",
                                             "AbsorbingStateReward"]
    assert t[2].unit == pytest.approx(shape.reward_per_nat)
    with pytest.raises(ValueError, match="expert_states"):
        ndi_reward(density, GaussianKernelCritic(3), reward_shape=shape, occupancy_entropy=1.0)
    plain = ndi_reward(density, GaussianKernelCritic(3), reward_shape=shape)
    assert "OccupancyEntropyReward" not in [type(x).__name__ for x in plain]  # the paper's reward by default


def test_evaluation_scores_its_episodes_against_themselves_and_leaves_the_memory_alone():
    """Both occupancy-scored terms satisfy the protocol evaluate_policy keys on; an evaluation measures
    its episodes' entropy among themselves, not against the training memory, which it does not touch."""
    from torchrl_ndi.envs import POINT_REACH_ID, make_env
    from torchrl_ndi.training import evaluate_policy
    from torchrl_ndi.transforms import DensityReward, MIReward, OccupancyScoredTerm

    env = make_env(POINT_REACH_ID, seed=0)
    dim = env.observation_spec["observation"].shape[-1]
    g = torch.Generator().manual_seed(0)
    t = OccupancyEntropyReward(dim, weight=1.0, mode="replace").fit_expert(torch.randn(500, dim, generator=g))
    assert isinstance(t, OccupancyScoredTerm)
    assert isinstance(MIReward(GaussianKernelCritic(dim)), OccupancyScoredTerm)
    assert not isinstance(DensityReward(MADE(dim, 2, hidden_sizes=(8,))), OccupancyScoredTerm)
    t.on_write(_batch(torch.zeros(200, dim)))  # a crowded memory: scored against it, every state pays the bound
    memory = t._memory.clone()
    result = evaluate_policy(env, None, num_episodes=3, max_steps=40, imitation_reward=t)
    assert torch.equal(t._memory, memory)
    states = torch.cat([r["next", "observation"] for r in result.rollouts])
    own = t.reward(states).reshape(-1)  # the episodes against themselves (fewer than memory_size: all of them)
    expected = torch.stack([chunk.sum() for chunk in torch.split(own, result.lengths.tolist())])
    torch.testing.assert_close(result.imitation_returns, expected.to(result.imitation_returns.dtype))
    with torch.no_grad():
        against_memory = t._term(states, t._memory).sum()
    assert float(against_memory) > float(expected.sum()) + 1.0  # far from the crowd: the memory would pay more


def test_diagnose_ndi_reward_tables_each_part_the_reward_block_turns_on():
    """The examples' diagnostic: from the shipped config's reward block, the MI term and the entropy term
    are tabled exactly when their weights are on, and the absorbing reward when absorbing states are."""
    from pathlib import Path

    import yaml

    from torchrl_ndi.data import random_policy_transitions
    from torchrl_ndi.envs import POINT_REACH_ID, make_env
    from torchrl_ndi.experts import expert_demonstrations
    from torchrl_ndi.training import diagnose_ndi_reward, mi_critic_from_config, ndi_reward_from_config

    block = yaml.safe_load((Path(__file__).parents[1] / "examples" / "config" / "ndi_sac.yaml").read_text())["reward"]
    demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=2, seed=0)
    obs_dim, act_dim = demos["observation"].shape[-1], demos["action"].shape[-1]
    density = MADE(obs_dim, act_dim, hidden_sizes=(16,))
    env = make_env(POINT_REACH_ID)
    rand = random_policy_transitions(env, episodes=2, max_steps=50, seed=0)

    def diagnostic(**overrides):
        reward = {**block, **overrides}
        critic = mi_critic_from_config(reward, demos)
        transform, shape = ndi_reward_from_config(reward, density, critic, demos, gamma=0.99,
                                                  random_transitions=rand, seed=0)
        return diagnose_ndi_reward(reward, transform, shape, demos, env, random_transitions=rand, seed=0), shape

    default, shape = diagnostic()
    assert default.mi_groups and not default.entropy_groups and default.absorbing == shape.absorbing
    both, _ = diagnostic(occupancy_entropy=1.0)
    assert [g.name for g in both.entropy_groups] == ["expert", "random policy"]
    assert any(k.startswith("with the entropy term") for k in both.checks)
    neither, _ = diagnostic(lambda_f=0.0, absorbing_states=False)
    assert not neither.mi_groups and not neither.entropy_groups and neither.absorbing is None
