"""The expert and random-policy returns that normalise a task's scores."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_ndi.envs.factory import make_env
from torchrl_ndi.envs.point_reach import POINT_REACH_ID, make_point_reach_expert
from torchrl_ndi.experts.manifest import ExpertManifest
from torchrl_ndi.experts.store import available_experts, expert_directory

__all__ = ["ReferenceReturns", "reference_returns"]


@dataclass(frozen=True)
class ReferenceReturns:
    """``R_expert`` and ``R_random`` of one task, and where they come from.

    Attributes:
        env_id: the task.
        expert_mean, expert_std: the deterministic expert's return.
        random_mean, random_std: the uniform-random policy's return.
        episodes: episodes behind each statistic.
        source: ``"manifest"`` (a shipped expert) or ``"analytic expert"`` (PointReach).
    """

    env_id: str
    expert_mean: float
    expert_std: float
    random_mean: float
    random_std: float
    episodes: int
    source: str


@lru_cache(maxsize=None)
def reference_returns(env_id: str, *, episodes: int = 25) -> ReferenceReturns:
    """The normalisation ``(R - R_random) / (R_expert - R_random)`` of ``env_id``.

    A shipped expert's statistics are read from its manifest. PointReach's come from its
    analytic expert (deterministic) and the uniform-random policy, ``episodes`` episodes each
    on env seed 0 and torch seed 0 (``episodes`` is ignored for manifests, which state their own).

    Raises:
        ValueError: the task has neither a shipped expert nor an analytic one.

    Examples:
        >>> from torchrl_ndi.envs import POINT_REACH_ID
        >>> from torchrl_ndi.experts import reference_returns
        >>> ref = reference_returns(POINT_REACH_ID)
        >>> ref.expert_mean > ref.random_mean
        True
    """
    if env_id in available_experts():
        m = ExpertManifest.read(expert_directory(env_id))
        return ReferenceReturns(env_id, m.expert_return_mean, m.expert_return_std, m.random_return_mean,
                                m.random_return_std, m.evaluation_episodes, "manifest")
    if env_id == POINT_REACH_ID:
        env = make_env(env_id, seed=0)
        policy = make_point_reach_expert()
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            expert = torch.tensor([env.rollout(50, policy, break_when_any_done=True).get(("next", "reward")).sum().item()
                                   for _ in range(episodes)])
        with torch.random.fork_rng(devices=[]):  # random actions come from torch's global generator
            torch.manual_seed(0)
            rand = torch.tensor([env.rollout(50).get(("next", "reward")).sum().item() for _ in range(episodes)])
        return ReferenceReturns(env_id, expert.mean().item(), expert.std().item(), rand.mean().item(),
                                rand.std().item(), episodes, "analytic expert")
    raise ValueError(f"No reference returns for {env_id!r}: it has no shipped expert (shipped: "
                     f"{available_experts() or 'none yet'}) and no analytic one.")
