"""benchmarks/imitation_return_gap.py: its parts add up to the evaluation's imitation return, a fall included."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from torchrl_ndi.data import random_policy_transitions
from torchrl_ndi.density import MADE
from torchrl_ndi.envs import make_env
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.training import mi_critic_from_config, ndi_reward_from_config
from torchrl_ndi.transforms import AbsorbingStateReward

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import imitation_return_gap as irg  # noqa: E402
from policy_pose import RunReward  # noqa: E402

ENV = "InvertedPendulum-v5"  # a random policy falls within a few steps


@pytest.fixture(scope="module")
def reward() -> RunReward:
    torch.manual_seed(0)
    block = yaml.safe_load((Path(__file__).parents[1] / "examples" / "config" / "ndi_sac.yaml").read_text())["reward"]
    block = {**block, "occupancy_entropy": 1.0}  # every part on: density, MI, entropy, absorbing
    demos = expert_demonstrations(ENV, num_trajectories=1, seed=0)
    density = MADE(demos["observation"].shape[-1], demos["action"].shape[-1], hidden_sizes=(16,))
    rand = random_policy_transitions(make_env(ENV), episodes=2, max_steps=50, seed=0)
    transform, shape = ndi_reward_from_config(block, density, mi_critic_from_config(block, demos), demos, gamma=0.99,
                                              random_transitions=rand, seed=0)
    return RunReward({"seed": 0}, ENV, density, demos, transform, shape)


def _random_policy(spec):
    def act(tensordict):
        tensordict["action"] = spec.rand()
        return tensordict
    return act


def test_the_parts_add_up_to_the_evaluations_imitation_return_and_a_fall_is_charged_the_steps_not_lived(reward):
    max_steps = 50
    spec = make_env(ENV).action_spec
    group = irg.score_policy(reward, "random", _random_policy(spec), episodes=3, max_steps=max_steps, seed=0)
    assert (group.lengths < max_steps).all()  # every episode fell
    absorbing = next(t for t in reward.transform if isinstance(t, AbsorbingStateReward)).absorbing_reward
    np.testing.assert_allclose(group.sums["fall"], absorbing * (max_steps - group.lengths), rtol=1e-6)
    assert (group.sums["fall"] < 0).all()
    # fewer states than the entropy's memory: its occupancy is all of them, so the two scorings agree exactly
    np.testing.assert_allclose(group.imitation(), group.evaluation, rtol=1e-4, atol=1e-3)


def test_rescoring_the_entropy_weight_moves_only_the_entropy_part(reward):
    spec = make_env(ENV).action_spec
    group = irg.score_policy(reward, "random", _random_policy(spec), episodes=2, max_steps=50, seed=1)
    assert np.abs(group.sums["entropy"]).sum() > 0
    np.testing.assert_allclose(group.imitation(0.0) + group.sums["entropy"], group.imitation(1.0), rtol=1e-6)
    np.testing.assert_allclose(group.imitation(0.5) * 2 - group.imitation(0.0), group.imitation(1.0), rtol=1e-5)


def test_the_demonstration_is_one_episode_of_its_own_length_without_a_fall(reward):
    group = irg.score_demonstration(reward, max_steps=1000)
    assert group.lengths.tolist() == [reward.demos.shape[0]] and group.sums["fall"].tolist() == [0.0]
    # the density part is the run's shaped log q of the demonstration's own pairs, computed here without the script
    with torch.no_grad():
        shaped = reward.shape(reward.density.log_prob(reward.demos["observation"], reward.demos["action"]))
    assert group.per_step("density") == pytest.approx(shaped.mean().item(), rel=1e-5)
    assert group.evaluation.tolist() == group.imitation().tolist()  # no evaluation scores it: its parts' sum


def test_win_probability_counts_pairs_and_halves_ties():
    assert irg.win_probability(np.array([3.0, 4.0]), np.array([1.0, 2.0])) == 1.0
    assert irg.win_probability(np.array([1.0]), np.array([1.0])) == 0.5
    assert irg.win_probability(np.array([1.0, 3.0]), np.array([2.0])) == 0.5
