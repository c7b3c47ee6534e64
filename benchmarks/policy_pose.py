"""Where a trained imitator ends up, and what its own run's density reward pays it there.

Rolls out a run folder's saved policy (deterministic) on its task and reports, beside the expert's
demonstration: the run's density reward per step (rebuilt from the run's own config and
``density.pt`` as ``examples/ndi_sac.py`` builds it), ``log q``, and the
policy's late state (mean of the last ``--tail`` steps) in expert standard deviations per
coordinate, with its spread there and the nearest expert state. A policy frozen in one pose
(Hopper's standing still, issue 15) shows as a late spread of 0 and tells which coordinates
the density lets it get away with. The policy's ``log q`` is also placed in the expert's robust
spreads from its median (the linear shapes' ``z``) against the expert's own high pairs, the steps
before the episode's end included: an unnormalised density (the EBM) can rise far above every
expert pair off the expert's support, which a reward unbounded above pays for
(``reward.ceiling_quantile``, docs/source/design.rst).

Usage::

    python benchmarks/policy_pose.py /root/runs/ndi_hopper/<row>/Hopper-v5/made_seed0 \\
        --out benchmarks/results/ndi_hopper/policy_pose_<row>_made_seed0.md
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.envs import Compose
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.data import random_policy_transitions
from torchrl_ndi.density import DensityModel
from torchrl_ndi.density.serialization import load_density
from torchrl_ndi.envs import make_env
from torchrl_ndi.experts import expert_demonstrations

from torchrl_ndi.training import load_policy, load_run_config, mi_critic_from_config, ndi_reward_from_config
from torchrl_ndi.transforms import DensityRewardShape

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import report_header  # noqa: E402


@dataclass
class RunReward:
    """A run folder's config, density, demonstrations and NDI reward, rebuilt as ``examples/ndi_sac.py`` builds them."""

    config: dict
    env_id: str
    density: DensityModel
    demos: TensorDictBase
    transform: Compose
    shape: DensityRewardShape


def run_reward(run_dir: Path, *, max_steps: int) -> RunReward:
    """The run's own reward: its config, its ``density.pt``, its seed's demonstrations and a random policy's pairs."""
    cfg = load_run_config(run_dir, resolve=True)
    env_id = cfg["env"]["name"]
    density = load_density(run_dir / "density.pt").eval()
    demos = expert_demonstrations(env_id, seed=cfg["seed"], **cfg["demonstrations"])
    random_pairs = random_policy_transitions(make_env(env_id), max_steps=max_steps, seed=cfg["seed"])
    transform, shape = ndi_reward_from_config(cfg["reward"], density, mi_critic_from_config(cfg["reward"], demos),
                                              demos, gamma=cfg["sac"]["gamma"], random_transitions=random_pairs,
                                              seed=cfg["seed"])
    return RunReward(cfg, env_id, density, demos, transform, shape)


@torch.no_grad()
def rollout(actor, env_id: str, seed: int, max_steps: int) -> tuple[torch.Tensor, torch.Tensor, float]:
    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    states, actions, ret = [], [], 0.0
    for _ in range(max_steps):
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            act = actor(TensorDict(observation=torch.as_tensor(obs, dtype=torch.float32), batch_size=[]))["action"]
        states.append(torch.as_tensor(obs, dtype=torch.float32))
        actions.append(act)
        obs, r, term, trunc, _ = env.step(act.numpy())
        ret += float(r)
        if term or trunc:
            break
    return torch.stack(states), torch.stack(actions), ret


def density_pull(density: DensityModel, states: torch.Tensor, actions: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    """``d log q / d s`` at each ``(s, a)``, per ``scale`` of each coordinate (shape ``[T, obs_dim]``)."""
    s = states.detach().clone().requires_grad_(True)
    (grad,) = torch.autograd.grad(density.log_prob(s, actions).sum(), s)
    return grad * scale


@torch.no_grad()
def shifted_log_q(density: DensityModel, states: torch.Tensor, actions: torch.Tensor, coordinate: int,
                  shifts: torch.Tensor) -> torch.Tensor:
    """The median ``log q`` of the pairs with ``states[:, coordinate]`` moved by each of ``shifts``."""
    out = []
    for shift in shifts:
        moved = states.clone()
        moved[:, coordinate] += shift
        out.append(density.log_prob(moved, actions).reshape(-1).median())
    return torch.stack(out)


def _row(values: torch.Tensor) -> str:
    return " | ".join(f"{float(v):.2f}" for v in values)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("run", type=Path, help="a run folder of examples/ndi_sac.py (best_policy.pt, density.pt)")
    p.add_argument("--which", default="best", choices=["best", "final"])
    p.add_argument("--seed", type=int, default=5, help="the rollout's env seed")
    p.add_argument("--max-steps", type=int, default=1000)
    p.add_argument("--tail", type=int, default=100, help="late state: the mean of this many last steps")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    actor, record, env_id = load_policy(args.run, which=args.which)
    run = run_reward(args.run, max_steps=args.max_steps)
    density, demos, shape = run.density, run.demos, run.shape
    states, actions, ret = rollout(actor, env_id, args.seed, args.max_steps)
    with torch.no_grad():
        log_q = density.log_prob(states, actions).reshape(-1)
        log_q_expert = density.log_prob(demos["observation"], demos["action"]).reshape(-1)
    z_policy, z_expert = ((lq - shape.center) / shape.spread for lq in (log_q, log_q_expert))
    expert_obs = demos["observation"]
    mu, sd = expert_obs.mean(0), expert_obs.std(0).clamp_min(1e-8)
    late = states[-args.tail:]
    z_late = (late.mean(0) - mu) / sd
    nearest = int((((expert_obs - late.mean(0)) / sd) ** 2).sum(-1).argmin())
    pull = density_pull(density, states, actions, sd)
    far = int(z_late.abs().argmax())
    toward = -float(torch.sign(z_late[far]))  # +1: the expert's mean is above the policy's
    steps = torch.arange(0, int(z_late[far].abs().ceil()) + 3)
    moved_log_q = shifted_log_q(density, states, actions, far, toward * steps * sd[far])
    _, _, header = report_header("A trained imitator's pose and its density reward", "policy_pose.py", threads=1)
    dims = " | ".join(str(i) for i in range(states.shape[-1]))
    lines = header + [
        "",
        f"Run `{args.run}` ({args.which} policy: {', '.join(f'{k} {v}' for k, v in record.items() if k != 'actor')}), "
        f"{env_id}, one deterministic episode (env seed {args.seed}): {states.shape[0]} steps, return {ret:.0f}.",
        "",
        "| pairs | density reward, median per step | mean per step | sum over the episode | log q, median |",
        "|---|---|---|---|---|",
        *(f"| {name} | {float(shape(lq).median()):.3f} | {float(shape(lq).mean()):.3f} | {float(shape(lq).sum()):.0f} "
          f"| {float(lq.median()):.2f} |" for name, lq in (("the policy's", log_q),
                                                           ("the expert's demonstration", log_q_expert))),
        "",
        "log q in the expert's robust spreads from its median, z = (log q - median) / spread "
        f"(median {shape.center:.2f}, spread {shape.spread:.3f} nats):",
        "",
        "| pairs | median z | 99 % | highest | share above the expert's 99 % | share above the expert's highest "
        "| mean z, last 20 steps | mean z, last 40 steps |",
        "|---|---|---|---|---|---|---|---|",
        *(f"| {name} | {float(zz.median()):.2f} | {float(zz.quantile(0.99)):.2f} | {float(zz.max()):.2f} "
          f"| {float((zz > z_expert.quantile(0.99)).float().mean()):.3f} | {float((zz > z_expert.max()).float().mean()):.3f} "
          f"| {float(zz[-20:].mean()):.2f} | {float(zz[-40:].mean()):.2f} |"
          for name, zz in (("the policy's", z_policy), ("the expert's demonstration", z_expert))),
        "",
        f"Observation coordinates in expert standard deviations from the expert's mean (last {args.tail} steps):",
        "",
        f"| | {dims} |",
        "|---|" + "---|" * states.shape[-1],
        f"| policy's late state | {_row(z_late)} |",
        f"| its spread (std) | {_row(late.std(0) / sd)} |",
        f"| nearest expert state (step {nearest}) | {_row((expert_obs[nearest] - mu) / sd)} |",
        "",
        f"Late action: {_row(actions[-args.tail:].mean(0))}; the expert's at step {nearest}: "
        f"{_row(demos['action'][nearest])}.",
        "",
        "Where the density pulls the policy's pairs: `d log q / d s`, in nats per expert standard deviation of each "
        "coordinate, over the policy's whole episode (a positive median: a larger value of that coordinate scores "
        "higher). Beside it, the policy's mean over the episode in expert stds from the expert's mean:",
        "",
        f"| | {dims} |",
        "|---|" + "---|" * states.shape[-1],
        f"| median d log q / d s (nats per expert std) | {_row(pull.median(0).values)} |",
        f"| share of the policy's pairs with d log q / d s > 0 | {_row((pull > 0).float().mean(0))} |",
        f"| policy's episode mean (expert stds) | {_row((states.mean(0) - mu) / sd)} |",
        "",
        f"Coordinate {far}, the late state's furthest from the expert's ({float(z_late[far]):+.2f} expert stds): the "
        "median `log q` of the policy's pairs with that coordinate of every state moved toward the expert's mean by "
        f"k expert stds (the expert's own median: {float(log_q_expert.median()):.2f}):",
        "",
        "| k | " + " | ".join(str(int(k)) for k in steps) + " |",
        "|---|" + "---|" * len(steps),
        f"| median log q | {_row(moved_log_q)} |",
    ]
    atomic_write_text("\n".join(lines) + "\n", args.out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
