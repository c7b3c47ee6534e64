"""Transitions of the uniform random policy: where an untrained learner starts, scored before training."""
from __future__ import annotations

import torch
from tensordict import TensorDict
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

__all__ = ["random_policy_transitions"]


@torch.no_grad()
def random_policy_transitions(env: EnvBase, *, episodes: int = 10, max_steps: int = 1000, seed: int = 0) -> TensorDict:
    """``episodes`` episodes of uniform random actions (the env's action spec), as flat transitions.

    Each episode ends at the env's first ``done`` or after ``max_steps`` steps. The env is
    seeded with ``seed`` and the global torch RNG is left as it was, so the call is
    repeatable and does not shift a run's other random draws. Neural Density Imitation
    (Kim et al., NeurIPS 2021) says nothing about these pairs; the library reads two things
    off them: the reward diagnostic's "random policy" group
    (:func:`~torchrl_ndi.metrics.diagnose_reward`) and the absorbing state's reward
    (:meth:`~torchrl_ndi.transforms.DensityRewardShape.from_demonstrations`), both before a
    long run.

    Examples:
        >>> from torchrl_ndi.data import random_policy_transitions
        >>> from torchrl_ndi.envs import POINT_REACH_ID, make_env
        >>> td = random_policy_transitions(make_env(POINT_REACH_ID), episodes=2, max_steps=20)
        >>> td.batch_dims, td["action"].shape[-1]
        (1, 2)
    """
    if episodes < 1 or max_steps < 1:
        raise ValueError(f"episodes and max_steps must be >= 1, got {episodes} and {max_steps}.")
    env.set_seed(int(seed))
    with torch.random.fork_rng(devices=[]), set_exploration_type(ExplorationType.RANDOM):
        torch.manual_seed(int(seed))
        rollouts = [env.rollout(max_steps, break_when_any_done=True).reshape(-1) for _ in range(episodes)]
    return torch.cat(rollouts)
