"""The reward diagnostic passes a reward that teaches and flags one with a flat floor."""
from __future__ import annotations

import pytest

from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.metrics import diagnose_reward


@pytest.fixture(scope="module")
def demos():
    return expert_demonstrations(POINT_REACH_ID, num_trajectories=2, seed=0)


def _distance_reward(demos):
    pairs = demos["observation"]

    def reward(obs, act):
        import torch
        return -torch.cdist(obs, pairs).min(-1).values  # minus the distance to the nearest expert state
    return reward


def test_sloped_reward_passes(demos, tmp_path):
    d = diagnose_reward(_distance_reward(demos), demos, make_env(POINT_REACH_ID), floor=-100.0,
                        random_episodes=4, max_steps=50)
    assert d.passed, d.to_markdown()
    assert [g.name for g in d.groups] == ["expert", "expert + 0.1 std", "expert + 0.5 std", "random policy"]
    assert d.groups[0].median == 0.0 and d.groups[-1].median < d.groups[1].median
    path = d.write(tmp_path / "reward_diagnostic.md")
    assert "| random policy |" in path.read_text()


def test_flat_floor_is_flagged(demos):
    base = _distance_reward(demos)

    def floored(obs, act):
        return base(obs, act).clamp_min(-0.01)  # every state a little off the support sits on the floor

    d = diagnose_reward(floored, demos, make_env(POINT_REACH_ID), floor=-0.01, random_episodes=4, max_steps=50)
    assert not d.passed
    assert not d.checks["under 10 % of the random policy's pairs on the floor"]
    assert d.groups[-1].at_floor > 0.5


def test_bad_arguments(demos):
    with pytest.raises(ValueError, match="random_episodes"):
        diagnose_reward(_distance_reward(demos), demos, make_env(POINT_REACH_ID), random_episodes=0)
    with pytest.raises(ValueError, match="not finite"):
        diagnose_reward(lambda o, a: o[:, 0] / 0.0 * 0.0, demos, make_env(POINT_REACH_ID), random_episodes=1,
                        max_steps=5)


def test_a_fall_worth_more_than_most_random_steps_is_flagged(demos):
    # issue 15, InvertedDoublePendulum-v5: the absorbing reward (-11.8) was above 91 % of a random
    # policy's steps, and NDI learned to fall; the check names the share
    from torchrl_ndi.data import random_policy_transitions

    env = make_env(POINT_REACH_ID)
    rand = random_policy_transitions(env, episodes=4, max_steps=50, seed=0)
    reward = _distance_reward(demos)
    r_rand = reward(rand["observation"], rand["action"])
    low, high = float(r_rand.quantile(0.05)), float(r_rand.quantile(0.5))
    good = diagnose_reward(reward, demos, env, absorbing=low, random_transitions=rand)
    bad = diagnose_reward(reward, demos, env, absorbing=high, random_transitions=rand)
    name = next(k for k in bad.checks if k.startswith("a fall is worth less"))
    assert good.passed and not bad.checks[name] and "(50 %)" in name
    assert bad.random_above_absorbing == pytest.approx(0.5, abs=0.05)
    assert f"absorbing reward (per step after a fall): {high}" in bad.to_markdown()
    # the given transitions are the random group (nothing rolled out again)
    assert good.groups[-1].count == rand.shape[0]


def test_mi_term_is_tabled_and_a_dominant_one_is_flagged(demos):
    # the MI term beside the density reward: its spread within each group against the expert-to-random
    # gap; lambda_f scales it linearly, so a small weight passes and a large one is flagged
    import torch

    from torchrl_ndi.data import random_policy_transitions
    from torchrl_ndi.transforms import GaussianKernelCritic, MIReward
    from torchrl_ndi.transforms.mi_reward import mi_reward_terms

    env = make_env(POINT_REACH_ID)
    rand = random_policy_transitions(env, episodes=4, max_steps=50, seed=0)
    critic = GaussianKernelCritic(demos["observation"].shape[-1])
    small, large = MIReward(critic, lambda_f=0.005), MIReward(critic, lambda_f=50.0)
    reward = _distance_reward(demos)
    d_small = diagnose_reward(reward, demos, env, random_transitions=rand, mi_reward=small.reward)
    d_large = diagnose_reward(reward, demos, env, random_transitions=rand, mi_reward=large.reward)
    name = lambda d: next(k for k in d.checks if k.startswith("the MI term varies less"))  # noqa: E731
    assert d_small.checks[name(d_small)] and not d_large.checks[name(d_large)]
    assert [g.name for g in d_small.mi_groups] == ["expert", "random policy"]
    # the tabled medians are lambda_f times r_f with each group's own transitions as the marginals
    s, n = rand["observation"], rand["next", "observation"]
    pool = torch.cat([s, n])
    r_f = mi_reward_terms(critic, s, n, gamma=0.99, standardization=(pool.mean(0), pool.std(0)))
    assert d_large.mi_groups[1].median == pytest.approx(50.0 * float(r_f.quantile(0.5)), rel=1e-4)
    assert d_large.mi_groups[1].median == pytest.approx(10_000 * d_small.mi_groups[1].median, rel=1e-4)
    assert "| random policy | 200 |" in d_small.to_markdown().split("MI term")[-1]
    with pytest.raises(ValueError, match="both"):
        small.reward(s, n, marginal_states=s)


def test_occupancy_entropy_term_is_tabled_and_one_that_outranks_imitation_is_flagged(demos):
    # a "random policy" spread five expert stds around the expert's states: it imitates worse (distance
    # reward) and occupies more (entropy term); a small weight keeps the expert first, a large one does not
    import torch

    from torchrl_ndi.transforms import OccupancyEntropyReward

    g = torch.Generator().manual_seed(0)
    spread = demos.clone()
    std = demos["next", "observation"].std(0)
    for key in ("observation", ("next", "observation")):
        spread.set(key, spread.get(key) + 5 * std * torch.randn(spread.get(key).shape, generator=g))
    dim = demos["observation"].shape[-1]
    small = OccupancyEntropyReward(dim, weight=1e-3).fit_expert(demos["next", "observation"])
    large = OccupancyEntropyReward(dim, weight=10.0).fit_expert(demos["next", "observation"])
    reward, env = _distance_reward(demos), make_env(POINT_REACH_ID)
    d_small = diagnose_reward(reward, demos, env, random_transitions=spread, entropy_reward=small.reward)
    d_large = diagnose_reward(reward, demos, env, random_transitions=spread, entropy_reward=large.reward)
    name = lambda d: next(k for k in d.checks if k.startswith("with the entropy term"))  # noqa: E731
    assert d_small.checks[name(d_small)] and not d_large.checks[name(d_large)], d_large.to_markdown()
    assert [e.name for e in d_large.entropy_groups] == ["expert", "random policy"]
    # the tabled medians are the term of each group's next states measured among themselves
    assert d_large.entropy_groups[1].median == pytest.approx(
        float(large.reward(spread["next", "observation"]).quantile(0.5)), rel=1e-4)
    assert d_large.entropy_groups[1].median > d_large.entropy_groups[0].median + 10.0  # more spread, more entropy
    assert "Occupancy entropy term" in d_small.to_markdown()
    assert "Occupancy entropy term" not in diagnose_reward(reward, demos, env, random_transitions=spread).to_markdown()
