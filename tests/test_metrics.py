from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from torchrl_ndi.agents import make_sac_actor
from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.experts import load_expert_policy
from torchrl_ndi.metrics import (
    StandardNormalPolicy,
    evaluations_held,
    expected_policy_kl,
    gaussian_kl,
    interquartile_mean,
    iqm_with_ci,
    normalized_score,
    policy_kl,
    steps_to_threshold,
)

FIXTURES = Path(__file__).parent / "data" / "experts"


def test_gaussian_kl_matches_torch():
    loc, scale = torch.randn(10, 3), torch.rand(10, 3) + 0.1
    loc_e, scale_e = torch.randn(10, 3), torch.rand(10, 3) + 0.1
    ref = torch.distributions.kl_divergence(
        torch.distributions.Independent(torch.distributions.Normal(loc, scale), 1),
        torch.distributions.Independent(torch.distributions.Normal(loc_e, scale_e), 1),
    )
    torch.testing.assert_close(gaussian_kl(loc, scale, loc_e, scale_e), ref)


def test_tanh_gaussian_kl_equals_the_pre_squash_kl():
    env = make_env(POINT_REACH_ID)
    o, a = env.observation_spec["observation"], env.action_spec
    pi, pi_e = make_sac_actor(o, a, hidden_sizes=(8,)), make_sac_actor(o, a, hidden_sizes=(8,))
    obs = torch.randn(1, 2)
    analytic = policy_kl(pi, pi_e, obs).item()
    # Monte Carlo KL of the squashed distributions themselves
    td = TensorDict(observation=obs, batch_size=[1])
    p = pi.get_dist(pi.get_dist_params(td.clone()))
    q = pi_e.get_dist(pi_e.get_dist_params(td.clone()))
    x = p.sample((20000,))
    mc = (p.log_prob(x) - q.log_prob(x)).mean().item()
    assert analytic == pytest.approx(mc, rel=0.05, abs=0.02)
    assert policy_kl(pi, pi, obs).abs().max() < 1e-6


def test_expected_kl_ranks_expert_self_below_random():
    expert = load_expert_policy(POINT_REACH_ID, root=FIXTURES)
    env = make_env(POINT_REACH_ID, seed=0)
    self_kl = expected_policy_kl(expert, expert, env, episodes=2, max_steps=50)
    random_kl = expected_policy_kl(StandardNormalPolicy(expert), expert, env, episodes=2, max_steps=50)
    assert self_kl == pytest.approx(0.0, abs=1e-6)
    assert random_kl > 1.0


def test_normalised_score_and_steps_to_threshold():
    torch.testing.assert_close(normalized_score([0.0, 5.0], random_return=0.0, expert_return=10.0),
                               torch.tensor([0.0, 0.5]))
    with pytest.raises(ValueError, match="must exceed"):
        normalized_score([1.0], random_return=5.0, expert_return=5.0)
    assert steps_to_threshold([1, 2, 3], [0.0, 0.1, 0.2], threshold=1.0) is None
    with pytest.raises(ValueError, match="increasing"):
        steps_to_threshold([2, 1], [0.0, 1.0], threshold=0.5)
    # held: from the first crossing (step 2) on, steps 2 and 4 stay at the level, step 3 falls back
    assert evaluations_held([1, 2, 3, 4], [0.0, 1.0, 0.4, 1.2], threshold=1.0) == (2, 3)
    assert evaluations_held([1, 2, 3], [0.0, 0.1, 0.2], threshold=1.0) == (0, 0)
    with pytest.raises(ValueError, match="differ in length"):
        evaluations_held([1, 2], [0.0], threshold=1.0)


def test_iqm_and_stratified_bootstrap():
    assert interquartile_mean([0, 1, 2, 3, 4, 5, 6, 100]) == pytest.approx(3.5)  # the outlier is trimmed
    rng = np.random.default_rng(0)
    few = {t: rng.normal(0.5, 0.2, 3).tolist() for t in "abc"}
    many = {t: rng.normal(0.5, 0.2, 30).tolist() for t in "abc"}
    est_few, est_many = iqm_with_ci(few, resamples=500), iqm_with_ci(many, resamples=500)
    for est in (est_few, est_many):
        assert est.low <= est.value <= est.high
    assert (est_many.high - est_many.low) < (est_few.high - est_few.low)  # more seeds, tighter interval
    assert est_many.low < 0.5 < est_many.high
    # a task with a single seed (a sweep still running) is a constant in every resample
    mixed = iqm_with_ci({"a": [0.2, 0.4, 0.9, 0.5], "b": [0.7]}, resamples=500)
    assert mixed.value == pytest.approx(interquartile_mean([0.2, 0.4, 0.9, 0.5, 0.7]))
    assert mixed.low <= mixed.value <= mixed.high and mixed.low < mixed.high
    # by hand: the pooled IQM over every resample of "a" (4^4 of them, equally likely) with b fixed
    import itertools
    exact = sorted(interquartile_mean([*r, 0.7]) for r in itertools.product([0.2, 0.4, 0.9, 0.5], repeat=4))
    assert exact[int(0.01 * len(exact))] <= mixed.low and mixed.high <= exact[int(0.99 * len(exact))]
    with pytest.raises(ValueError, match="at least one score"):
        iqm_with_ci({"a": []})
