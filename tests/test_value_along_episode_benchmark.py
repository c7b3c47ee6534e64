"""benchmarks/value_along_episode.py: the realised discounted return it sets beside the critic's values."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import value_along_episode  # noqa: E402


def test_a_fall_is_worth_nothing_after_it_and_a_time_limit_bootstraps():
    rewards = torch.tensor([1.0, 2.0, 4.0])
    fell = value_along_episode.discounted_to_go(rewards, 0.5, terminated=True)
    assert fell.tolist() == [1.0 + 0.5 * 2.0 + 0.25 * 4.0, 2.0 + 0.5 * 4.0, 4.0]
    cut = value_along_episode.discounted_to_go(rewards, 0.5, terminated=False, bootstrap=8.0)
    assert cut.tolist() == [3.0 + 0.125 * 8.0, 4.0 + 0.25 * 8.0, 4.0 + 0.5 * 8.0]
    # a constant reward over a long episode approaches r / (1 - gamma)
    long = value_along_episode.discounted_to_go(torch.ones(2000), 0.99, terminated=True)
    assert long[0].item() == pytest.approx((1 - 0.99 ** 2000) / 0.01)
    with pytest.raises(ValueError, match="one episode"):
        value_along_episode.discounted_to_go(torch.ones(2, 3), 0.99, terminated=True)
