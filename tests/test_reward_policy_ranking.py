"""benchmarks/reward_policy_ranking.py: the SAELBO's MI term sees a collapsed occupancy; a masked fall has no tail."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import reward_policy_ranking as rpr  # noqa: E402


def _episodes(policy: str, states: torch.Tensor, episodes: int = 2) -> list[dict]:
    n = states.shape[0] // episodes
    return [{"policy": policy, "obs": states[i * n:(i + 1) * n - 1], "next_obs": states[i * n + 1:(i + 1) * n]}
            for i in range(episodes)]


@pytest.mark.parametrize("critic", rpr.MI_CRITICS)
def test_mi_term_pays_a_spreading_occupancy_more_than_one_that_jitters_in_place(critic):
    g = torch.Generator().manual_seed(0)
    # a smooth walk that ranges far (each state predicts the next) and a jitter around one point
    walk = torch.cumsum(0.3 * torch.randn(800, 4, generator=g), 0)
    jitter = 0.01 * torch.randn(800, 4, generator=g)
    eps = _episodes("walk", walk) + _episodes("jitter", jitter)
    r_f = rpr.mi_terms(eps, critic, obs_dim=4, gamma=0.99, marginal_samples=300, seed=0, expert_states=walk)
    walk_mean = torch.cat(r_f[:2]).mean()
    jitter_mean = torch.cat(r_f[2:]).mean()
    assert all(r.shape == (399,) for r in r_f)
    assert walk_mean > jitter_mean + 0.5, (walk_mean, jitter_mean)


def test_a_masked_fall_is_worth_nothing_after_it_and_an_absorbing_one_its_tail():
    r = torch.full((10,), -1.0)
    masked = rpr.value(r, fell=True, absorbing=0.0, gamma=0.9)
    absorbing = rpr.value(r, fell=True, absorbing=-2.0, gamma=0.9)
    assert masked == pytest.approx(-(1 - 0.9**10) / 0.1)
    assert absorbing == pytest.approx(masked - 2.0 * 0.9**10 / 0.1)
    assert rpr.value(r, fell=False, absorbing=-2.0, gamma=0.9) == pytest.approx(masked)


def test_log_q_table_places_each_policy_in_the_experts_iqr_units_and_flags_pairs_above_the_expert():
    expert = torch.arange(101, dtype=torch.float64)  # median 50, IQR 50 (quartiles 25 and 75), 99 % quantile 99
    eps = [{"policy": "below"}, {"policy": "above"}]
    log_q = [torch.full((10,), 0.0), torch.full((10,), 150.0)]
    lines = rpr._log_q_table(log_q, expert, ["below", "above"], eps)
    below = next(x for x in lines if x.startswith("| below |"))
    above = next(x for x in lines if x.startswith("| above |"))
    # (0 - 50) / 50 = -1 at every quantile, none above the expert's 99 %; (150 - 50) / 50 = 2, all above it
    assert below == "| below | -1.0 | -1.0 | -1.0 | 0.000 |"
    assert above == "| above | 2.0 | 2.0 | 2.0 | 1.000 |"


def test_entropy_term_charges_a_policy_that_jitters_in_place_and_not_one_spread_like_the_expert():
    g = torch.Generator().manual_seed(1)
    expert = torch.randn(1200, 4, generator=g)
    like_expert = torch.randn(1200, 4, generator=g)
    jitter = 0.01 * torch.randn(1200, 4, generator=g)
    eps = _episodes("like-expert", like_expert) + _episodes("jitter", jitter)
    ent = rpr.entropy_terms(eps, expert, seed=0)
    assert all(t.shape == (599,) for t in ent)
    assert abs(float(torch.cat(ent[:2]).mean())) < 0.6  # the expert's spread: about 0 nats
    # 100 times narrower in 4 dimensions: about 4 log 100 = 18 nats a step less
    assert float(torch.cat(ent[2:]).mean()) == pytest.approx(-4 * 4.605, rel=0.1)
