"""How sharp the energy model gets with the paper's learning rate for its gain and with the gain's own rate.

    python benchmarks/ebm_scale.py --out benchmarks/results/ebm_scale.md

Two measurements, each for ``gain_lr=1e-4`` (the paper's rate for every parameter, the behaviour
before issue 15) and ``gain_lr=1e-2`` (the default since), with every other setting at its default
(256 x 256 tanh, spectral norm, SSM-VR, Adam 1e-4, batch 256, 200 epochs, seed 0):

- a 2-D Gaussian (2000 samples, the one of ``tests/test_ebm_scale.py``): the learned score's mean
  norm over that of the true score on 500 fresh samples, and their mean cosine;
- Hopper-v5 with 1 shipped demonstration: the learned gain, the range of ``log q`` over the
  demonstration, and ``log q`` of the all-zero state-action pair.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch
from tensordict import TensorDict

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import ROOT, report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402
from torchrl_ndi.density import EnergyModel  # noqa: E402
from torchrl_ndi.experts import expert_demonstrations  # noqa: E402
from torchrl_ndi.objectives import SlicedScoreMatchingLoss  # noqa: E402
from torchrl_ndi.training import fit_density  # noqa: E402

MEAN = torch.tensor([1.0, -1.0])
COV = torch.tensor([[1.0, 0.5], [0.5, 0.5]])


def _gaussian(n: int, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return MEAN + torch.randn(n, 2, generator=g) @ torch.linalg.cholesky(COV).T


def gaussian_row(gain_lr: float) -> str:
    torch.manual_seed(0)
    x = _gaussian(2000, seed=0)
    ebm = EnergyModel(1, 1)
    fit_density(SlicedScoreMatchingLoss(ebm), TensorDict(observation=x[:, :1], action=x[:, 1:], batch_size=[2000]),
                gain_lr=gain_lr, progress=False)
    test = _gaussian(500, seed=1).requires_grad_(True)
    (score,) = torch.autograd.grad(ebm.log_prob(test[:, :1], test[:, 1:]).sum(), test)
    true = -(test - MEAN) @ torch.linalg.inv(COV)
    ratio = (score.norm(dim=1).mean() / true.norm(dim=1).mean()).item()
    cosine = torch.nn.functional.cosine_similarity(score, true, dim=1).mean().item()
    gain = ebm.sharpness_parameters()[0].exp().item()
    return f"| 2-D Gaussian | {gain_lr:g} | {gain:.2f} | score norm ratio {ratio:.3f}, cosine {cosine:.3f} |"


def hopper_row(gain_lr: float) -> str:
    demos = expert_demonstrations("Hopper-v5", num_trajectories=1, seed=0)
    torch.manual_seed(0)
    ebm = EnergyModel(demos["observation"].shape[-1], demos["action"].shape[-1])
    fit_density(SlicedScoreMatchingLoss(ebm), demos, gain_lr=gain_lr, progress=False)
    with torch.no_grad():
        log_q = ebm.log_prob(demos["observation"], demos["action"])
        zero = ebm.log_prob(torch.zeros_like(demos["observation"][:1]), torch.zeros_like(demos["action"][:1])).item()
    gain = ebm.sharpness_parameters()[0].exp().item()
    return (f"| Hopper-v5, 1 demonstration | {gain_lr:g} | {gain:.2f} | log q over the demonstration "
            f"{log_q.min():.1f} to {log_q.max():.1f} (median {log_q.median():.1f}); all-zero pair {zero:.1f} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "ebm_scale.md"))
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    _, _, lines = report_header("Energy model sharpness: the gain's learning rate (issue 15)", "ebm_scale.py",
                                args.threads)
    lines += ["", "| data | gain_lr | learned gain | result |", "|---|---|---|---|"]
    lines += [row(lr) for row in (gaussian_row, hopper_row) for lr in (1e-4, 1e-2)]
    atomic_write_text("\n".join(lines) + "\n", args.out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
