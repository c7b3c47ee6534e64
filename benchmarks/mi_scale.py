"""How much the MI term weighs beside the density reward, with the fixed and the adaptive kernel critic.

    python benchmarks/mi_scale.py --out benchmarks/results/mi_scale.md

For each task (1 shipped demonstration, seed 0): the default EBM is fitted as ``examples/ndi_sac.py``
fits it (SSM-VR, 256 x 256, 200 epochs) and the default robust density reward built from it; then
three groups of transitions are scored, each its own marginals (as
:meth:`~torchrl_ndi.transforms.MIReward.reward` does, the way the MI term pays a policy whose
occupancy they are):

- ``expert``: the demonstration;
- ``random policy``: 10 episodes of uniform random actions;
- ``zero action``: 10 episodes of all-zero actions, a policy that does the least (on Hopper and
  Walker2d it stands and falls, the "standing still" of issue 15).

For each critic (``fixed``: :class:`~torchrl_ndi.transforms.GaussianKernelCritic`, bandwidth 1 and
offset 1, the default; ``adaptive``: :class:`~torchrl_ndi.transforms.AdaptiveKernelCritic`) the
table gives the NWJ bound of ``I(s_t; s_{t+1})`` on the group (nats) and ``r_f`` (``lambda_f = 1``)
per transition, median and 5 %-95 %. The last table puts the MI term's 5 %-95 % width at
``lambda_f`` 0.005, 0.1 and 1 beside the density reward's fall from the expert's median to the random
policy's: the reward diagnostic's check (a width above the gap outweighs the imitation signal).
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import ROOT, report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402
from torchrl_ndi.data import random_policy_transitions  # noqa: E402
from torchrl_ndi.envs import make_env  # noqa: E402
from torchrl_ndi.experts import expert_demonstrations  # noqa: E402
from torchrl_ndi.training import fit_density, make_density_loss  # noqa: E402
from torchrl_ndi.transforms import (  # noqa: E402
    AdaptiveKernelCritic,
    DensityRewardShape,
    GaussianKernelCritic,
    MIReward,
)

LAMBDAS = (0.005, 0.1, 1.0)


def zero_action_transitions(env, *, episodes: int, max_steps: int, seed: int):
    """``episodes`` episodes of all-zero actions, as flat transitions."""
    env.set_seed(seed)
    zero = torch.zeros(env.action_spec.shape)
    return torch.cat([env.rollout(max_steps, policy=lambda td: td.set("action", zero.clone()),
                                  break_when_any_done=True).reshape(-1) for _ in range(episodes)])


def nwj_bound(critic, states: torch.Tensor, next_states: torch.Tensor) -> float:
    """``E_joint[f] - E_marginals[exp f] / e`` on the group, in the marginals' standardised units."""
    pool = torch.cat([states, next_states])
    loc, scale = pool.mean(0), pool.std(0).clamp_min(1e-6)
    x, y = (states - loc) / scale, (next_states - loc) / scale
    if isinstance(critic, AdaptiveKernelCritic):
        return critic.adapt(x, y)
    f = critic.pairwise_standardized(x, y)
    off = ~torch.eye(f.shape[0], dtype=torch.bool)
    return float(f.diagonal().mean() - f[off].exp().mean() / math.e)


def quantiles(x: torch.Tensor) -> tuple[float, float, float]:
    q05, med, q95 = torch.quantile(x.double().reshape(-1), torch.tensor([0.05, 0.5, 0.95], dtype=torch.float64))
    return float(q05), float(med), float(q95)


def task_rows(env_name: str) -> tuple[list[str], list[str]]:
    demos = expert_demonstrations(env_name, num_trajectories=1, seed=0)
    obs_dim, act_dim = demos["observation"].shape[-1], demos["action"].shape[-1]
    torch.manual_seed(0)
    loss = make_density_loss("ebm", obs_dim, act_dim, hidden_sizes=[256, 256], num_components=1,
                             spectral_norm=True, ssm_variant="ssm_vr", device="cpu")
    fit_density(loss, demos, epochs=200, batch_size=256, lr=1e-4, validation_fraction=0.1, seed=0, progress=False)
    env = make_env(env_name, seed=0)
    groups = {"expert": demos,
              "random policy": random_policy_transitions(env, episodes=10, max_steps=1000, seed=0),
              "zero action": zero_action_transitions(env, episodes=10, max_steps=1000, seed=0)}
    shape = DensityRewardShape.from_demonstrations(loss.density, demos, random_transitions=groups["random policy"])
    density_median = {}
    for name, td in groups.items():
        with torch.no_grad(), loss.density.scoring():
            density_median[name] = quantiles(shape(loss.density.log_prob(td["observation"], td["action"])))[1]
    gap = density_median["expert"] - density_median["random policy"]
    rows, weights = [], []
    for critic_name, make in (("fixed", lambda: GaussianKernelCritic(obs_dim)),
                              ("adaptive", lambda: AdaptiveKernelCritic(obs_dim))):
        width = 0.0
        for name, td in groups.items():
            s, n = td["observation"], td["next", "observation"]
            bound = nwj_bound(make(), s, n)
            q05, med, q95 = quantiles(MIReward(make(), lambda_f=1.0).reward(s, n))
            width = max(width, q95 - q05) if name != "zero action" else width
            rows.append(f"| {env_name} | {critic_name} | {name} | {s.shape[0]} | {density_median[name]:.3f} | "
                        f"{bound:.2f} | {med:.2f} [{q05:.2f}, {q95:.2f}] |")
        weights.append(f"| {env_name} | {critic_name} | {gap:.3f} | "
                       + " | ".join(f"{lam * width:.3g} ({lam * width / gap:.2f})" for lam in LAMBDAS) + " |")
    return rows, weights


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", nargs="+", default=["Hopper-v5", "Walker2d-v5"])
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "mi_scale.md"))
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    _, _, lines = report_header("The MI term's weight beside the density reward (issue 15)", "mi_scale.py",
                                args.threads)
    rows, weights = [], []
    for env_name in args.envs:
        r, w = task_rows(env_name)
        rows += r
        weights += w
    lines += ["", "Each group's transitions are its own marginals. Density reward: the default robust shape, median "
              "per transition. NWJ bound: nats. r_f: lambda_f = 1, median [5 %, 95 %].", "",
              "| task | critic | transitions | n | density reward | NWJ bound | r_f |", "|---|---|---|---|---|---|---|",
              *rows, "",
              "The MI term's width (5 %-95 % of lambda_f r_f, the larger of the expert's and the random policy's) "
              "at each lambda_f, and in brackets its ratio to the density reward's expert-to-random gap:", "",
              "| task | critic | gap | " + " | ".join(f"lambda_f = {lam:g}" for lam in LAMBDAS) + " |",
              "|---|---|---|" + "---|" * len(LAMBDAS), *weights]
    atomic_write_text("\n".join(lines) + "\n", args.out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
