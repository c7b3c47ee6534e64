"""Deterministic evaluation of a policy on the true environment reward."""
from __future__ import annotations

import contextlib
from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_ndi.transforms.absorbing import AbsorbingStateReward
from torchrl_ndi.transforms.reward_term import OccupancyScoredTerm

__all__ = ["EvaluationResult", "evaluate_policy"]


@dataclass
class EvaluationResult:
    """Per-episode returns of an evaluation.

    Attributes:
        returns: true env return of each episode.
        lengths: length of each episode.
        imitation_returns: return of each episode under the imitation reward (when a
            reward transform was given), used for the paper's model selection. Over the whole
            episode limit: an episode that ended in a fall is charged the absorbing state's
            reward for each step it did not live (see :func:`evaluate_policy`).
        rollouts: the episodes themselves (flat transitions), for further metrics.
    """

    returns: torch.Tensor
    lengths: torch.Tensor
    imitation_returns: torch.Tensor | None
    rollouts: list[TensorDictBase]

    @property
    def mean_return(self) -> float:
        return self.returns.mean().item()

    @property
    def std_return(self) -> float:
        return self.returns.std(unbiased=False).item()


def _parts(transform) -> list:
    return list(transform) if hasattr(transform, "__iter__") else [transform]


def _absorbing_part(transform):
    """The :class:`~torchrl_ndi.transforms.AbsorbingStateReward` of a reward transform, if any."""
    return next((t for t in _parts(transform) if isinstance(t, AbsorbingStateReward)), None)


@torch.no_grad()
def evaluate_policy(
    env: EnvBase,
    policy,
    *,
    num_episodes: int,
    max_steps: int,
    imitation_reward=None,
    exploration_type: ExplorationType = ExplorationType.DETERMINISTIC,
) -> EvaluationResult:
    """Runs ``num_episodes`` episodes of ``policy`` (deterministic by default) on ``env``.

    Args:
        env: the evaluation env, returning the true task reward at ``("next", "reward")``.
        policy: a TorchRL policy.

    Keyword Args:
        num_episodes: episodes to run.
        max_steps: step limit of each episode.
        imitation_reward: optional transform (e.g. ``Compose(DensityReward, MIReward)``)
            applied to a copy of the episodes (all together) to score each under the
            imitation reward; a part scored against the policy's occupancy (the MI term, the
            occupancy entropy: :class:`~torchrl_ndi.transforms.OccupancyScoredTerm`) measures
            them against those episodes, not the training memory.
        exploration_type: defaults to ``DETERMINISTIC`` (the squashed mean action).
    """
    if num_episodes < 1:
        raise ValueError(f"num_episodes must be >= 1, got {num_episodes}.")
    returns, lengths, imitation, rollouts = [], [], [], []
    with set_exploration_type(exploration_type):
        for _ in range(num_episodes):
            rollout = env.rollout(max_steps, policy, break_when_any_done=True).reshape(-1)
            returns.append(rollout["next", "reward"].sum().item())
            lengths.append(rollout.shape[0])
            rollouts.append(rollout)
    if imitation_reward is not None:
        # all episodes scored together, the occupancy-scored terms' marginals drawn from them (the evaluated
        # policy's own occupancy, not the training memory): every visited state counts, and a
        # one-step episode is not a batch of one
        with contextlib.ExitStack() as stack:
            for part in _parts(imitation_reward):
                if isinstance(part, OccupancyScoredTerm):
                    stack.enter_context(part.own_marginals())
            scored = imitation_reward(torch.cat(rollouts, 0).clone())["next", "reward"].reshape(-1)
        imitation = [chunk.sum().item() for chunk in torch.split(scored, lengths)]
        absorbing = _absorbing_part(imitation_reward)
        if absorbing is not None:
            # the transform gave each fall the discounted value of its absorbing tail (or, in
            # relative form, measured every reward from the absorbing one), right for SAC's
            # targets; an undiscounted episode sum of the rewards themselves must instead charge
            # the absorbing reward for every step the episode did not live, or a policy that falls
            # at once (a short sum of negative rewards) outscores one that imitates for the whole
            # episode
            for i, rollout in enumerate(rollouts):
                if absorbing.relative:
                    imitation[i] += absorbing.absorbing_reward * lengths[i]
                if bool(rollout["next", absorbing.terminated_key].reshape(-1)[-1]):
                    imitation[i] += absorbing.absorbing_reward * (max_steps - lengths[i])
                    if not absorbing.relative:
                        imitation[i] -= absorbing.gamma * absorbing.absorbing_value
    return EvaluationResult(
        returns=torch.tensor(returns),
        lengths=torch.tensor(lengths),
        imitation_returns=torch.tensor(imitation) if imitation_reward is not None else None,
        rollouts=rollouts,
    )
