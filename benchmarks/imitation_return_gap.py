"""Does a run's own reward still prefer the expert to what the run learned?

A Hopper run of plain NDI that settles into a steady gait below the expert's (issue 15: 0.75-0.87
of the expert's return for hundreds of thousands of steps) has either a reward that no longer tells
that gait from the expert's, or a learner that does not find its way to a gait the reward prefers.
This script tells the two apart for a run folder. It rebuilds the run's own NDI reward (its config,
its ``density.pt``, its seed's demonstration, as ``examples/ndi_sac.py`` builds it:
``benchmarks/policy_pose.py``'s ``run_reward``) and scores whole episodes under it for

- the shipped expert (deterministic) from fresh start states, and the expert with Gaussian action
  noise of a few sizes (gaits whose task return falls with the noise);
- a joint-space PD controller that stands still, without and with action noise (the trap of
  issue 15);
- the run's saved policy (``best_policy.pt``: the paper's pick, the best imitation return seen);
- the demonstration itself (the pairs the density was fitted to, summed over its own length).

Each group's episodes are their own marginals for the MI and occupancy-entropy parts, and a fall is
charged the absorbing reward for every step the episode did not live, as the run's evaluations
score them (``torchrl_ndi.training.evaluate_policy``; its number is the column "evaluation's"). The
report gives each group's task return, normalised score, imitation return and per-step part of
each term, then the same imitation returns with the occupancy-entropy term at other weights
(recomputed from the per-episode sums, no new rollouts): the probability that an expert episode
outscores one of the run's policy (Mann-Whitney), and the rank correlation (Spearman) of the
imitation return with the task return over every episode scored. From the run's evaluation log
it gives the rank correlation of the evaluations' imitation return with their task return.

Usage::

    python benchmarks/imitation_return_gap.py /root/runs/ndi_hopper/<row>/Hopper-v5/made_seed1 [more run folders] \\
        --out benchmarks/results/ndi_hopper/imitation_return_gap.md
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from scipy.stats import mannwhitneyu, spearmanr
from tensordict import TensorDictBase

from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.envs import make_env
from torchrl_ndi.experts import load_expert_policy, reference_returns
from torchrl_ndi.metrics import normalized_score
from torchrl_ndi.sweeps.report import read_scalar_csv
from torchrl_ndi.training import evaluate_policy, load_policy
from torchrl_ndi.transforms import AbsorbingStateReward, DensityReward, MIReward, OccupancyEntropyReward

sys.path.insert(0, str(Path(__file__).resolve().parent))
from policy_pose import RunReward, run_reward  # noqa: E402
from reward_policy_ranking import standing_action  # noqa: E402
from sac_throughput import report_header  # noqa: E402

#: evaluation seeds apart from the run's own (its eval env is seeded ``seed + 10_000``)
EVAL_SEED_OFFSET = 20_000
PARTS = ("density", "MI", "entropy", "fall")


@dataclass
class Group:
    """A policy's episodes and what the run's reward pays each of them."""

    name: str
    returns: np.ndarray
    lengths: np.ndarray
    evaluation: np.ndarray  # imitation return as the run's evaluations score it (the demonstration: its parts' sum)
    sums: dict[str, np.ndarray]  # per-episode sums of each part

    def imitation(self, entropy_scale: float = 1.0) -> np.ndarray:
        """Imitation returns with the occupancy-entropy part scaled by ``entropy_scale``."""
        return self.sums["density"] + self.sums["MI"] + self.sums["fall"] + entropy_scale * self.sums["entropy"]

    def per_step(self, part: str) -> float:
        return float(self.sums[part].sum() / self.lengths.sum())


class ActionNoise:
    """A policy's action plus Gaussian noise of ``sigma``, clipped to the action bounds."""

    def __init__(self, policy, sigma: float, low: torch.Tensor, high: torch.Tensor, seed: int):
        self.policy, self.sigma, self.low, self.high = policy, sigma, low, high
        self.generator = torch.Generator().manual_seed(seed)

    def __call__(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict = self.policy(tensordict)
        noise = torch.randn(tensordict["action"].shape, generator=self.generator) * self.sigma
        tensordict["action"] = (tensordict["action"] + noise).clamp(self.low, self.high)
        return tensordict


class StandingController:
    """``benchmarks/reward_policy_ranking.py``'s joint-space PD controller that stands still, as a TorchRL policy."""

    def __init__(self, low: torch.Tensor, high: torch.Tensor):
        self.low, self.high = low, high

    def __call__(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = standing_action(tensordict["observation"], self.low.shape[-1])
        tensordict["action"] = action.clamp(self.low, self.high)
        return tensordict


@torch.no_grad()
def episode_sums(reward: RunReward, transitions: TensorDictBase, lengths: list[int], max_steps: int) -> dict:
    """Each episode's sum of each part of the run's reward, the pooled transitions their own marginals."""
    per_step = {part: torch.zeros(transitions.shape[0]) for part in ("density", "MI", "entropy")}
    fall_charge = torch.zeros(len(lengths))
    for part in reward.transform:
        if isinstance(part, DensityReward):
            per_step["density"] = part.reward(transitions["observation"], transitions["action"]).reshape(-1)
        elif isinstance(part, MIReward):
            per_step["MI"] = part.reward(transitions["observation"], transitions["next", "observation"]).reshape(-1)
        elif isinstance(part, OccupancyEntropyReward) and part.weight > 0:
            per_step["entropy"] = part.reward(transitions["next", "observation"]).reshape(-1)
        elif isinstance(part, AbsorbingStateReward):
            ends = torch.tensor(lengths).cumsum(0) - 1
            fell = transitions["next", part.terminated_key].reshape(-1)[ends].float()
            fall_charge = part.absorbing_reward * fell * (max_steps - torch.tensor(lengths))
    sums = {name: np.array([chunk.sum().item() for chunk in torch.split(v, lengths)]) for name, v in per_step.items()}
    sums["fall"] = fall_charge.numpy()
    return sums


def score_policy(reward: RunReward, name: str, policy, *, episodes: int, max_steps: int, seed: int) -> Group:
    env = make_env(reward.env_id, seed=seed)
    result = evaluate_policy(env, policy, num_episodes=episodes, max_steps=max_steps, imitation_reward=reward.transform)
    lengths = result.lengths.tolist()
    return Group(name, result.returns.numpy(), result.lengths.numpy(), result.imitation_returns.numpy(),
                 episode_sums(reward, torch.cat(result.rollouts, 0), lengths, max_steps))


def score_demonstration(reward: RunReward, max_steps: int) -> Group:
    """The demonstration the density was fitted to, one episode over its own length."""
    demos = reward.demos
    sums = episode_sums(reward, demos, [demos.shape[0]], max_steps)
    sums["fall"] = np.zeros(1)  # it did not fall: it is shorter than the limit by the steps skipped
    group = Group("demonstration (fitted pairs)", np.array([demos["next", "reward"].sum().item()]),
                  np.array([demos.shape[0]]), np.zeros(1), sums)
    group.evaluation = group.imitation()  # no evaluation scores it: the column shows its parts' sum
    return group


def evaluation_log_correlation(run_dir: Path, max_steps: int) -> tuple[float, int, float, int]:
    """Spearman of the run's evaluations' imitation return with their task return: all, and whole-episode ones."""
    eval_dir = run_dir / "logs" / "scalars" / "eval"
    steps, task = read_scalar_csv(eval_dir / "return.csv")
    imit = dict(zip(*read_scalar_csv(eval_dir / "imitation_return.csv")))
    length = dict(zip(*read_scalar_csv(eval_dir / "episode_length.csv")))
    rows = [(t, imit[s], length.get(s, 0.0)) for s, t in zip(steps, task) if s in imit]
    whole = [(t, i) for t, i, n in rows if n >= max_steps]

    def rho(pairs):
        return float(spearmanr(*zip(*pairs)).statistic) if len(pairs) > 2 else float("nan")
    return rho([(t, i) for t, i, _ in rows]), len(rows), rho(whole), len(whole)


def win_probability(a: np.ndarray, b: np.ndarray) -> float:
    """P(an episode of ``a`` outscores one of ``b``), ties half (the Mann-Whitney U over ``len(a) len(b)``)."""
    return float(mannwhitneyu(a, b).statistic / (len(a) * len(b)))


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="+", type=Path, help="run folders of examples/ndi_sac.py")
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--noise", type=float, nargs="*", default=[0.1, 0.2, 0.3], help="action noise sizes for the expert")
    p.add_argument("--weights", type=float, nargs="*", default=[0.0, 0.25, 0.5, 1.0],
                   help="occupancy-entropy weights to rescore at")
    p.add_argument("--max-steps", type=int, default=1000)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    _, _, lines = report_header("A run's own reward: the expert against what the run learned",
                                "imitation_return_gap.py", args.threads)
    lines += ["", f"{args.episodes} deterministic episodes a policy (noisy ones: the policy's mean action plus "
              "Gaussian noise), env seeds from the run's seed + 20000. Imitation return: the run's whole reward "
              "over the episode, a fall charged the absorbing reward for the steps not lived; density, MI, "
              "entropy, fall: per-step means of each part (reward units).", ""]
    summary = ["## Summary", "",
               "Per run: mean imitation return of the expert's episodes and of the run's policy's, P(expert > run's "
               "policy), and Spearman(imitation, task return) over all episodes scored, at each occupancy-entropy "
               "weight (the runs': 1).", "",
               "| run | run's policy score | weight | expert | run's policy | stand | P(expert > run's) | Spearman |",
               "|---|---|---|---|---|---|---|---|"]
    for run_dir in args.runs:
        reward = run_reward(run_dir, max_steps=args.max_steps)
        ref = reference_returns(reward.env_id)
        entropy = next((t for t in reward.transform if isinstance(t, OccupancyEntropyReward)), None)
        run_weight = entropy.weight if entropy is not None else 0.0
        seed = reward.config["seed"] + EVAL_SEED_OFFSET
        expert = load_expert_policy(reward.env_id)
        actor, record, _ = load_policy(run_dir, which="best")
        spec = make_env(reward.env_id).action_spec
        common = dict(episodes=args.episodes, max_steps=args.max_steps, seed=seed)
        # evaluate_policy acts deterministically: the noisy policies add their noise to the mean action
        expert_g = score_policy(reward, "expert", expert, **common)
        groups = [score_demonstration(reward, args.max_steps), expert_g]
        groups += [score_policy(reward, f"expert + noise {sigma}", ActionNoise(expert, sigma, spec.low, spec.high,
                                                                               seed=seed + i), **common)
                   for i, sigma in enumerate(args.noise)]
        stand = StandingController(spec.low, spec.high)
        stand_g = score_policy(reward, "stand", stand, **common)
        groups += [stand_g, score_policy(reward, "stand + noise 0.3",
                                         ActionNoise(stand, 0.3, spec.low, spec.high, seed=seed), **common)]
        run_g = score_policy(reward, f"run's best_policy.pt ({record.get('frames', '?')} frames)", actor, **common)
        groups.append(run_g)
        rel = run_dir.relative_to(run_dir.parents[2])
        lines += [f"## {rel}", "", "| episodes of | n | task return | score | length | imitation return "
                  "| evaluation's | density | MI | entropy | fall |", "|---|---|---|---|---|---|---|---|---|---|---|"]
        for g in groups:
            score = normalized_score(g.returns, random_return=ref.random_mean, expert_return=ref.expert_mean)
            parts = " | ".join(f"{g.per_step(k):.3f}" for k in PARTS)
            lines.append(f"| {g.name} | {len(g.returns)} | {g.returns.mean():.0f} +- {g.returns.std():.0f} "
                         f"| {score.mean():.3f} | {g.lengths.mean():.0f} | {g.imitation().mean():.1f} +- "
                         f"{g.imitation().std():.1f} | {g.evaluation.mean():.1f} | {parts} |")
        rho_all, n_all, rho_whole, n_whole = evaluation_log_correlation(run_dir, args.max_steps)
        lines += ["", f"- the run's evaluations: Spearman(imitation return, task return) = {rho_all:.2f} over {n_all}, "
                  f"{rho_whole:.2f} over the {n_whole} with whole {args.max_steps}-step episodes", ""]
        run_score = normalized_score(run_g.returns, random_return=ref.random_mean, expert_return=ref.expert_mean).mean()
        episodes = groups[1:]  # the demonstration is not an episode of the limit's length
        task = np.concatenate([g.returns for g in episodes])
        for w in args.weights if run_weight > 0 else [0.0]:
            scale = w / run_weight if run_weight > 0 else 1.0
            rho = spearmanr(task, np.concatenate([g.imitation(scale) for g in episodes])).statistic
            summary.append(f"| {rel} | {run_score:.3f} | {w:g} | {expert_g.imitation(scale).mean():.1f} "
                           f"| {run_g.imitation(scale).mean():.1f} | {stand_g.imitation(scale).mean():.1f} "
                           f"| {win_probability(expert_g.imitation(scale), run_g.imitation(scale)):.2f} | {rho:.2f} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text("\n".join(lines[:5] + summary + [""] + lines[5:]) + "\n", args.out)
    print("\n".join(summary))


if __name__ == "__main__":
    main()
