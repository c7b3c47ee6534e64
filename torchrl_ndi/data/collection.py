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
    max_steps: int,
    seed: int,
    num_trajectories: int | None = None,
    indices=None,
    seed_each: bool = False,
    exploration_type: ExplorationType = ExplorationType.DETERMINISTIC,
) -> TensorDict:
    """Runs ``policy`` for some episodes and returns their flat transitions.

    Each episode stops at ``max_steps`` or when the env says done; its transitions get a
    ``trajectory`` index. Only the transitions are kept: the policy's own outputs besides the
    action (a tanh-Gaussian's ``loc`` and ``scale``) are dropped.

    Two seeding modes:

    * ``seed_each=False`` (default): the env and torch are seeded once with ``seed``, and the
      episodes ``0 .. num_trajectories - 1`` follow one another, so the set is repeatable as a whole.
    * ``seed_each=True``: episode ``i`` of ``indices`` runs with the env and torch seeded
      ``seed + i``, so any subset is reproducible without the others: a shipped file can hold
      the first few and the rest be generated on demand (how the experts' demonstrations are
      recorded, :mod:`torchrl_ndi.experts`).

    Either way the recording depends on ``seed`` alone, not on the caller's random state: torch's
    generators are seeded inside :func:`torch.random.fork_rng` and restored afterwards, so sampled
    actions (``ExplorationType.RANDOM``) repeat, and the caller's own random stream is left as it was.

    Args:
        env: the environment.
        policy: a TorchRL policy (a module writing ``"action"``).

    Keyword Args:
        max_steps: episode length limit.
        seed: the env's and torch's seed (``seed_each``: the base seed).
        num_trajectories: how many episodes, numbered from 0 (or give ``indices``).
        indices: which episodes (``seed_each=True`` only); their numbers become the
            ``trajectory`` index.
        seed_each: see above.
        exploration_type: ``DETERMINISTIC`` (the mean action) or ``RANDOM`` (sampled actions).
    """
    if (num_trajectories is None) == (indices is None):
        raise ValueError("Give num_trajectories or indices, not both or neither.")
    if indices is not None and not seed_each:
        raise ValueError("indices pick episodes by their own seeds: pass seed_each=True.")
    indices = list(range(num_trajectories)) if indices is None else [int(i) for i in indices]
    if not indices:
        raise ValueError(f"At least one trajectory is needed, got num_trajectories={num_trajectories}.")
    episodes = []
    with torch.random.fork_rng(), set_exploration_type(exploration_type):
        if not seed_each:
            env.set_seed(int(seed))
            torch.manual_seed(int(seed))
        for i in indices:
            if seed_each:
                env.set_seed(int(seed) + i)
                torch.manual_seed(int(seed) + i)
            rollout = env.rollout(max_steps, policy, break_when_any_done=True).reshape(-1)
            rollout.set(TRAJECTORY_KEY, torch.full(rollout.shape, i, dtype=torch.int64))
            episodes.append(rollout.exclude("loc", "scale"))
    return torch.cat(episodes, 0)
