"""The density reward's spread and absorbing defaults before and after the near-deterministic-expert fix.

    python benchmarks/reward_shape_defaults.py --out benchmarks/results/reward_shape_defaults.md

For each task with an expert (the shipped ones and PointReach's analytic one), each density model
(MADE, EBM) fitted as ``examples/ndi_sac.py`` fits it (its config's density block: 256 x 256,
spectral norm, Adam 1e-4, batch 256, 200 epochs, 10 % validation; 1 demonstration, seed 0), and
two reward settings:

- ``before``: the interquartile spread of the expert's ``log q`` alone (``spread_noise=None``) and
  the perturbed absorbing reward (``absorbing="perturbed"``), the defaults until 2026-12-18;
- ``after``: the defaults (``spread_noise=0.1``, ``absorbing="off_support"``),

the reward diagnostic (:func:`torchrl_ndi.metrics.diagnose_reward`) on the same random-policy
transitions (10 episodes, seed 0): the spread, the absorbing reward, the share of the random
policy's pairs on the floor and above the absorbing reward, and how many checks held.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch
from omegaconf import OmegaConf

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import ROOT, report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402
from torchrl_ndi.data import random_policy_transitions  # noqa: E402
from torchrl_ndi.envs import POINT_REACH_ID, make_env  # noqa: E402
from torchrl_ndi.experts import expert_demonstrations  # noqa: E402
from torchrl_ndi.metrics import diagnose_reward  # noqa: E402
from torchrl_ndi.training import fit_density, make_density_loss  # noqa: E402
from torchrl_ndi.transforms import DensityReward, DensityRewardShape  # noqa: E402

TASKS = (POINT_REACH_ID, "InvertedPendulum-v5", "InvertedDoublePendulum-v5", "Hopper-v5", "Walker2d-v5")
SETTINGS = {"before": dict(spread_noise=None, absorbing="perturbed"), "after": {}}


def fitted_density(task: str, model: str, seed: int):
    cfg = OmegaConf.load(ROOT / "examples" / "config" / "ndi_sac.yaml").density
    demos = expert_demonstrations(task, num_trajectories=1, seed=seed)
    torch.manual_seed(seed)
    loss = make_density_loss(model, demos["observation"].shape[-1], demos["action"].shape[-1],
                             hidden_sizes=cfg.hidden_sizes, num_components=cfg.num_components,
                             spectral_norm=cfg.spectral_norm, ssm_variant=cfg.ssm_variant)
    fit_density(loss, demos, epochs=cfg.epochs, batch_size=cfg.batch_size, lr=cfg.lr,
                validation_fraction=cfg.validation_fraction, seed=seed, progress=False)
    return loss.density.eval(), demos


def rows(task: str, model: str, seed: int) -> list[str]:
    density, demos = fitted_density(task, model, seed)
    env = make_env(task)
    rand = random_policy_transitions(env, seed=seed)
    out = []
    for name, kwargs in SETTINGS.items():
        shape = DensityRewardShape.from_demonstrations(density, demos, random_transitions=rand, seed=seed, **kwargs)
        d = diagnose_reward(DensityReward(density, shape=shape).reward, demos, env, floor=shape.floor,
                            absorbing=shape.absorbing, random_transitions=rand, seed=seed)
        random_group = d.groups[-1]
        out.append(f"| {task} | {model} | {name} | {shape.spread:.4g} | {shape.absorbing:.2f} | "
                   f"{random_group.median:.2f} | {100 * random_group.at_floor:.0f} % | "
                   f"{100 * d.random_above_absorbing:.0f} % | "
                   f"{sum(d.checks.values())} of {len(d.checks)} |")
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--tasks", default=",".join(TASKS))
    p.add_argument("--models", default="made,ebm")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "reward_shape_defaults.md"))
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    _, _, lines = report_header("Density reward defaults: spread and absorbing reward (issue 15)",
                                "reward_shape_defaults.py", args.threads)
    lines += ["", "Random policy: 10 uniform-action episodes. `above fall`: share of its pairs whose reward is "
              "above the absorbing reward (a fall must be worth less than most of them).", "",
              "| task | model | setting | spread | absorbing | random median | random on floor | above fall "
              "| checks held |", "|---|---|---|---|---|---|---|---|---|"]
    for task in args.tasks.split(","):
        for model in args.models.split(","):
            lines += rows(task, model, args.seed)
            atomic_write_text("\n".join(lines) + "\n", args.out)  # partial results survive an interruption
    print("\n".join(lines))


if __name__ == "__main__":
    main()
