from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict


@pytest.fixture(autouse=True)
def _seed():
    torch.manual_seed(0)


def make_batch(n: int, obs_dim: int = 3, act_dim: int = 2, *, terminated=None) -> TensorDict:
    """A flat batch of transitions in TorchRL's layout."""
    term = torch.zeros(n, 1, dtype=torch.bool) if terminated is None else terminated.reshape(n, 1)
    return TensorDict(
        observation=torch.randn(n, obs_dim),
        action=torch.rand(n, act_dim) * 2 - 1,
        next=TensorDict(
            observation=torch.randn(n, obs_dim),
            reward=torch.zeros(n, 1),
            terminated=term,
            truncated=torch.zeros(n, 1, dtype=torch.bool),
            done=term.clone(),
            batch_size=[n],
        ),
        batch_size=[n],
    )
