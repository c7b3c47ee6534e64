"""A check of a fitted imitation reward before a long run: expert, perturbed-expert and random states."""
from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.envs import EnvBase

from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.data.perturbation import perturb_pairs
from torchrl_ndi.data.random_rollouts import random_policy_transitions
from torchrl_ndi.transforms.reward_term import next_key

__all__ = ["RewardDiagnostic", "RewardGroupStatistics", "diagnose_reward"]


@dataclass
class RewardGroupStatistics:
    """Per-transition reward statistics of one group of state-action pairs."""

    name: str
    count: int
    median: float
    q05: float
    q95: float
    at_floor: float
    """Share of the group's rewards within ``1e-3`` of the floor (a flat floor gives no gradient)."""
    distinct: float
    """Distinct reward values per transition (``1.0``: every transition scored differently)."""


@dataclass
class RewardDiagnostic:
    """What :func:`diagnose_reward` measured, with its ranking checks.

    ``auc[(a, b)]`` is the probability that a random transition of group ``a`` has a higher
    reward than one of group ``b``; ``checks`` says which of the expected orderings held.
    """

    groups: list[RewardGroupStatistics]
    auc: dict[tuple[str, str], float]
    checks: dict[str, bool] = field(default_factory=dict)
    floor: float | None = None
    absorbing: float | None = None
    """The absorbing state's reward (a fall's, per step), when given."""
    random_above_absorbing: float | None = None
    """Share of the random policy's rewards above :attr:`absorbing`, when it is given."""
    mi_groups: list[RewardGroupStatistics] = field(default_factory=list)
    """The MI term's statistics on the expert's and the random policy's transitions, when given."""
    entropy_groups: list[RewardGroupStatistics] = field(default_factory=list)
    """The occupancy entropy term's statistics on the expert's and the random policy's next states, when given."""

    @property
    def passed(self) -> bool:
        """Whether every check held."""
        return all(self.checks.values())

    def to_markdown(self) -> str:
        """The statistics and checks as a Markdown table and list."""
        lines = ["| pairs | n | median | 5 % | 95 % | at floor | distinct |", "|---|---|---|---|---|---|---|"]
        for g in self.groups:
            lines.append(f"| {g.name} | {g.count} | {g.median:.3f} | {g.q05:.3f} | {g.q95:.3f} | "
                         f"{100 * g.at_floor:.1f} % | {g.distinct:.2f} |")
        lines += ["", f"floor: {self.floor}" if self.floor is not None else "floor: none"]
        if self.absorbing is not None:
            lines.append(f"absorbing reward (per step after a fall): {self.absorbing}")
        lines.append("")
        lines += [f"- P(reward[{a}] > reward[{b}]) = {v:.3f}" for (a, b), v in self.auc.items()]
        lines += [""] + [f"- [{'x' if ok else ' '}] {name}" for name, ok in self.checks.items()]
        for title, column, groups in (
                ("MI term (lambda_f * r_f; each group's transitions are their own marginals):", "transitions",
                 self.mi_groups),
                ("Occupancy entropy term (in the reward's units; each group's states are their own occupancy):",
                 "next states", self.entropy_groups)):
            if groups:
                lines += ["", title, "", f"| {column} | n | median | 5 % | 95 % |", "|---|---|---|---|---|"]
                lines += [f"| {g.name} | {g.count} | {g.median:.4g} | {g.q05:.4g} | {g.q95:.4g} |" for g in groups]
        return "\n".join(lines) + "\n"

    def write(self, path: str | os.PathLike) -> Path:
        """Writes :meth:`to_markdown` to ``path`` atomically."""
        return atomic_write_text("# Reward diagnostic\n\n" + self.to_markdown(), path)


def _auc(a: torch.Tensor, b: torch.Tensor) -> float:
    a, b = a[:2000], b[:2000]
    return ((a[:, None] > b[None, :]).float() + 0.5 * (a[:, None] == b[None, :]).float()).mean().item()


@torch.no_grad()
def diagnose_reward(
    reward,
    demonstrations: TensorDictBase,
    env: EnvBase,
    *,
    floor: float | None = None,
    absorbing: float | None = None,
    random_transitions: TensorDictBase | None = None,
    random_episodes: int = 10,
    max_steps: int = 1000,
    perturbation_scales: tuple[float, ...] = (0.1, 0.5),
    mi_reward: Callable[[torch.Tensor, torch.Tensor], torch.Tensor] | None = None,
    entropy_reward: Callable[[torch.Tensor], torch.Tensor] | None = None,
    observation_key: NestedKey = "observation",
    action_key: NestedKey = "action",
    seed: int = 0,
) -> RewardDiagnostic:
    """Scores expert pairs, expert pairs perturbed by noise, and a random policy's pairs.

    Run it on a fitted reward before a long training run: an imitation reward that teaches
    ranks the expert's own pairs above slightly perturbed ones, those above a random policy's,
    and keeps distinguishing random pairs (no flat floor). Used on the density reward of Neural
    Density Imitation (Kim et al., "Imitation with Neural Density Models", NeurIPS 2021); any
    per-transition reward works.

    Args:
        reward: a callable ``(observation, action) -> reward`` of shape ``[N]`` or ``[N, 1]``,
            e.g. :meth:`DensityReward.reward <torchrl_ndi.transforms.DensityReward.reward>`.
        demonstrations: flat expert transitions.
        env: the task's env (its action spec gives the random policy and the action bounds).

    Keyword Args:
        floor: the reward's lower bound, to count pairs sitting on it.
        absorbing: the absorbing state's reward; checked to be below 90 % of the random
            policy's rewards (above them, falling at once pays better than what an untrained
            learner's steps earn, and SAC learns to fall).
        random_transitions: the random policy's transitions, when already rolled out
            (:func:`~torchrl_ndi.data.random_policy_transitions`); otherwise rolled out here.
        random_episodes: episodes of the uniform random policy. Default ``10``.
        max_steps: step limit of each random episode. Default ``1000``.
        perturbation_scales: Gaussian noise on the expert's ``(s, a)``, in units of the
            expert's per-dimension std (actions clipped to their bounds). Default ``(0.1, 0.5)``.
        mi_reward: a callable ``(states, next_states) -> term`` (``[N]`` or ``[N, 1]``) that
            scores transitions with themselves as the marginals, e.g. :meth:`MIReward.reward
            <torchrl_ndi.transforms.MIReward.reward>`; then the MI term is tabled on the
            expert's and the random policy's transitions (both need ``("next", observation_key)``),
            and checked to vary less, within each group (its 5 %-95 % range), than the reward
            falls from the expert's median to the random policy's: a larger one outweighs the
            imitation signal, which ``lambda_f = 0.005`` (the paper's) should not.
        entropy_reward: a callable ``next_states -> term`` (``[N]`` or ``[N, 1]``) that measures
            states against themselves as the occupancy, e.g. :meth:`OccupancyEntropyReward.reward
            <torchrl_ndi.transforms.OccupancyEntropyReward.reward>`; then that term is tabled on the
            expert's and the random policy's next states, and the expert's median reward plus
            its median term is checked to stay above the random policy's: a term that reverses that
            ranking pays a policy for spreading out more than for imitating.
        observation_key, action_key: where ``s`` and ``a`` live.
        seed: seeds the noise and the random policy.

    Returns:
        A :class:`RewardDiagnostic`; ``.to_markdown()`` is the table, ``.write(path)`` saves it.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.envs import POINT_REACH_ID, make_env
        >>> from torchrl_ndi.experts import expert_demonstrations
        >>> from torchrl_ndi.metrics import diagnose_reward
        >>> demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=1, seed=0)
        >>> goal = demos["observation"].mean(0)
        >>> d = diagnose_reward(lambda s, a: -(s - goal).norm(dim=-1), demos, make_env(POINT_REACH_ID),
        ...                     random_episodes=2, max_steps=50)
        >>> [g.name for g in d.groups]
        ['expert', 'expert + 0.1 std', 'expert + 0.5 std', 'random policy']
    """
    if random_episodes < 1:
        raise ValueError(f"random_episodes must be >= 1, got {random_episodes}.")
    if any(s <= 0 for s in perturbation_scales):
        raise ValueError(f"perturbation_scales must be > 0, got {perturbation_scales}.")
    obs, act = demonstrations.get(observation_key), demonstrations.get(action_key)
    generator = torch.Generator(device=obs.device).manual_seed(int(seed))
    space = env.action_spec.space
    low = torch.as_tensor(space.low, device=act.device, dtype=act.dtype)
    high = torch.as_tensor(space.high, device=act.device, dtype=act.dtype)

    def score(o: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        r = torch.as_tensor(reward(o, a)).reshape(o.shape[0])
        if not bool(torch.isfinite(r).all()):
            raise ValueError("The reward is not finite on some pairs; check the density and its shape.")
        return r.float().cpu()

    groups = {"expert": score(obs, act)}
    for s in perturbation_scales:
        groups[f"expert + {s:g} std"] = score(*perturb_pairs(obs, act, s, generator=generator,
                                                              action_low=low, action_high=high))
    rand = random_transitions if random_transitions is not None else random_policy_transitions(
        env, episodes=random_episodes, max_steps=max_steps, seed=seed)
    groups["random policy"] = score(rand.get(observation_key).to(obs.device), rand.get(action_key).to(act.device))

    stats = [_statistics(name, r, floor) for name, r in groups.items()]
    names = list(groups)
    auc = {(a, b): _auc(groups[a], groups[b]) for a, b in zip(names[:-1], names[1:])}
    checks = {f"{a} ranks above {b} (P > 0.5)": v > 0.5 for (a, b), v in auc.items()}
    auc[("expert", "random policy")] = _auc(groups["expert"], groups["random policy"])
    checks["expert ranks above random policy (P > 0.9)"] = auc[("expert", "random policy")] > 0.9
    if floor is not None:
        checks["under 10 % of the random policy's pairs on the floor"] = stats[-1].at_floor < 0.1
    checks["random policy's pairs distinguished (over half distinct)"] = stats[-1].distinct > 0.5
    above = None if absorbing is None else (groups["random policy"] > absorbing).float().mean().item()
    if above is not None:
        checks[f"a fall is worth less than 90 % of the random policy's steps ({100 * above:.0f} %)"] = above >= 0.9
    next_observation_key = next_key(observation_key)
    groups_of_transitions = (("expert", demonstrations), ("random policy", rand))

    def term_statistics(term_fn, keys, what: str, hint: str) -> list[RewardGroupStatistics]:
        """``term_fn`` on each group's ``keys`` (the group its own marginals), as statistics."""
        out = []
        for name, td in groups_of_transitions:
            inputs = [td.get(key, None) for key in keys]
            if any(x is None for x in inputs):
                raise KeyError(f"{what} needs {' and '.join(map(repr, keys))} in the {name}'s transitions.")
            term = torch.as_tensor(term_fn(*(x.to(obs.device) for x in inputs))).reshape(-1)
            if not bool(torch.isfinite(term).all()):
                raise ValueError(f"The {what} is not finite on some transitions; {hint}.")
            out.append(_statistics(name, term.float().cpu(), None))
        return out

    mi_stats = []
    if mi_reward is not None:
        mi_stats = term_statistics(mi_reward, (observation_key, next_observation_key), "mi_reward", "check the critic")
        gap = stats[0].median - stats[-1].median
        width = max(g.q95 - g.q05 for g in mi_stats)
        checks[f"the MI term varies less than the expert-to-random reward gap ({width:.3g} against {gap:.3g})"] = (
            width < gap)
    entropy_stats = []
    if entropy_reward is not None:
        entropy_stats = term_statistics(entropy_reward, (next_observation_key,), "entropy_reward", "check its expert fit")
        expert_total = stats[0].median + entropy_stats[0].median
        random_total = stats[-1].median + entropy_stats[-1].median
        checks[f"with the entropy term the expert still ranks above the random policy (medians {expert_total:.3g} "
               f"against {random_total:.3g})"] = expert_total > random_total
    return RewardDiagnostic(stats, auc, checks, floor, absorbing, above, mi_stats, entropy_stats)


def _statistics(name: str, r: torch.Tensor, floor: float | None) -> RewardGroupStatistics:
    q05, med, q95 = torch.quantile(r, torch.tensor([0.05, 0.5, 0.95])).tolist()
    at_floor = 0.0 if floor is None else (r <= floor + 1e-3).float().mean().item()
    return RewardGroupStatistics(name, r.numel(), med, q05, q95, at_floor, r.unique().numel() / r.numel())
