"""Recording demonstrations by running a policy in a TorchRL environment."""
from __future__ import annotations

import torch
from tensordict import TensorDict
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_ndi.data.demonstrations import TRAJECTORY_KEY

__all__ = ["collect_demonstrations"]


@torch.no_grad()
def collect_demonstrations(
    env: EnvBase,
    policy,
    *,
    num_trajectories: int,
    max_steps: int,
    seed: int,
    exploration_type: ExplorationType = ExplorationType.DETERMINISTIC,
) -> TensorDict:
    """Runs ``policy`` for ``num_trajectories`` episodes and returns their flat transitions.

    Each episode stops at ``max_steps`` or when the env says done. Transitions get a
    ``trajectory`` index; the env is seeded once with ``seed`` so the set is repeatable.
    """
    if num_trajectories < 1:
        raise ValueError(f"num_trajectories must be >= 1, got {num_trajectories}.")
    env.set_seed(int(seed))
    episodes = []
    with set_exploration_type(exploration_type):
        for i in range(num_trajectories):
            rollout = env.rollout(max_steps, policy, break_when_any_done=True)
            rollout = rollout.reshape(-1)
            rollout.set(TRAJECTORY_KEY, torch.full(rollout.shape, i, dtype=torch.int64))
            episodes.append(rollout)
    return torch.cat(episodes, 0)
