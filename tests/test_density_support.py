"""DensitySupportMetrics: where evaluated pairs lie under the density, in the expert's own log q."""
from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

from torchrl_ndi.agents import make_sac_actor
from torchrl_ndi.density import DensityModel
from torchrl_ndi.density.base import gaussian_log_prob
from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.metrics import DensitySupportMetrics
from torchrl_ndi.training import BestPolicyEvaluator
from torchrl_ndi.transforms import DensityRewardShape, expert_log_probs


class _StandardGaussian(DensityModel):
    """N(0, I) over (s, a): a known density whose mode is above every sample of it."""

    def log_prob_standardized(self, z: torch.Tensor) -> torch.Tensor:
        return gaussian_log_prob(z, torch.zeros(()), torch.zeros(())).sum(-1)


def _pairs(x: torch.Tensor) -> TensorDict:
    return TensorDict(observation=x[:, :3], action=x[:, 3:], batch_size=[x.shape[0]])


@pytest.fixture
def setup():
    g = torch.Generator().manual_seed(0)
    expert = _pairs(torch.randn(2000, 4, generator=g))
    density = _StandardGaussian(3, 1)  # standardisation left at the identity: log q is N(0, I)'s
    return density, expert, DensitySupportMetrics.from_demonstrations(density, expert)


def test_the_expert_itself_sits_at_zero_with_no_pair_above_its_highest(setup):
    density, expert, support = setup
    g = torch.Generator().manual_seed(1)
    fresh = [_pairs(torch.randn(500, 4, generator=g)) for _ in range(3)]  # more episodes of the same expert
    m = support(fresh)
    assert abs(m["eval/log_q_z_median"]) < 0.15
    assert m["eval/share_above_expert_max"] < 0.01  # 1 in 2001 in expectation
    assert support([expert])["eval/share_above_expert_max"] == 0.0  # its own highest pair is not above itself


def test_a_density_peak_shows_as_pairs_above_the_expert_and_a_high_tail(setup):
    density, expert, support = setup
    log_q = expert_log_probs(density, expert).double()
    q25, median, q75 = torch.quantile(log_q, torch.tensor([0.25, 0.5, 0.75], dtype=torch.float64)).tolist()
    spread = (q75 - q25) / 1.349
    mode = -4 * 0.5 * math.log(2 * math.pi)  # log N(0; 0, I_4), above every sample's
    # an episode that wanders far off the support (distance 6) and spends its last 20 steps at the mode
    far = torch.full((80, 4), 3.0)
    episode = _pairs(torch.cat([far, torch.zeros(20, 4)]))
    m = support([episode])
    assert m["eval/share_above_expert_max"] == pytest.approx(0.2)
    assert m["eval/log_q_z_tail"] == pytest.approx((mode - median) / spread, rel=1e-5)
    far_log_q = mode - 0.5 * 4 * 9.0
    assert m["eval/log_q_z_median"] == pytest.approx((far_log_q - median) / spread, rel=1e-5)
    assert m["eval/log_q_z_median"] < -10 < 0 < m["eval/log_q_z_tail"]


def test_the_tail_is_per_episode_and_a_reward_shape_sets_the_units(setup):
    density, expert, _ = setup
    shape = DensityRewardShape.from_log_probs(torch.linspace(-10.0, -2.0, 101), kind="log_standardized")
    support = DensitySupportMetrics.from_demonstrations(density, expert, shape=shape, tail=5)
    assert (support.center, support.spread) == (shape.center, shape.spread)
    short = _pairs(torch.zeros(3, 4))  # shorter than the tail: all of it counts
    long = _pairs(torch.cat([torch.zeros(10, 4), torch.full((5, 4), 1.0)]))
    m = support([short, long])
    mode = -2 * math.log(2 * math.pi)
    at_one = mode - 2.0
    expected = ((mode - shape.center) / shape.spread + (at_one - shape.center) / shape.spread) / 2
    assert m["eval/log_q_z_tail"] == pytest.approx(expected, rel=1e-5)


def test_bad_input_is_refused_with_a_reason(setup):
    density, expert, support = setup
    with pytest.raises(ValueError, match="finite"):
        DensitySupportMetrics(density, expert_log_q=torch.tensor([0.0, float("nan")]))
    with pytest.raises(ValueError, match="spread"):
        DensitySupportMetrics(density, expert_log_q=torch.zeros(5), spread=0.0)
    with pytest.raises(TypeError, match="DensityModel"):
        DensitySupportMetrics(torch.nn.Linear(1, 1), expert_log_q=torch.zeros(5))
    with pytest.raises(KeyError, match="action"):
        support([TensorDict(observation=torch.zeros(4, 3), batch_size=[4])])
    with pytest.raises(ValueError, match="episodes"):
        support([])


def test_the_evaluator_logs_them_beside_its_own_and_refuses_a_clash(tmp_path):
    env = make_env(POINT_REACH_ID, seed=1)
    actor = make_sac_actor(env.observation_spec["observation"], env.action_spec, hidden_sizes=(16,))
    obs_dim, act_dim = env.observation_spec["observation"].shape[-1], env.action_spec.shape[-1]
    density = _StandardGaussian(obs_dim, act_dim)
    support = DensitySupportMetrics(density, expert_log_q=torch.linspace(-20.0, -5.0, 50))
    evaluator = BestPolicyEvaluator(env, actor, episodes=2, max_steps=20, path=tmp_path / "best.pt",
                                    extra_metrics=support)
    result, metrics = evaluator.evaluate(100)
    assert metrics["eval/share_above_expert_max"] == support(result)["eval/share_above_expert_max"]
    assert {"eval/return", "eval/log_q_z_median", "eval/log_q_z_tail"} <= set(metrics)
    clashing = BestPolicyEvaluator(env, actor, episodes=1, max_steps=5, path=tmp_path / "b.pt",
                                   extra_metrics=lambda result: {"eval/return": 0.0})
    with pytest.raises(ValueError, match="eval/return"):
        clashing.evaluate(100)
    with pytest.raises(TypeError, match="callable"):
        BestPolicyEvaluator(env, actor, episodes=1, max_steps=5, path=tmp_path / "c.pt", extra_metrics=3)
