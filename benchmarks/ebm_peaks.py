"""How high a fitted density's ``log q`` rises near the expert's pairs, where a learner can look for it.

A learner maximising ``log q`` is an optimiser of it. This benchmark does what that optimiser can
do: gradient ascent on ``log q`` from every expert pair, each coordinate kept within ``r`` expert
standard deviations (the density's standardisation) of where it started, for several ``r``.
Values are in the expert's robust spreads from its median, ``z = (log q - median) / spread``, spread
the interquartile range / 1.349 of the expert's own ``log q``
(:class:`~torchrl_ndi.metrics.DensitySupportMetrics`, what every NDI evaluation logs). The expert's
pairs should be near the density's modes, so ascent should stay near the expert's highest pair.
It also gives the median ``z`` of the expert's pairs with Gaussian noise of ``n`` expert stds, the
slope that points a learner back.

Usage (the run folders' own fits; each ``--density`` is ``label=path/to/density.pt``)::

    python benchmarks/ebm_peaks.py --env Hopper-v5 --seed 2 \\
        --density "ebm, sliced=/root/runs/ndi_hopper/<row>/Hopper-v5/ebm_seed2/density.pt" \\
        --density "ebm, denoising 0.3=/root/runs/ndi_hopper/<dsm row>/Hopper-v5/ebm_seed2/density.pt" \\
        --out benchmarks/results/ebm_peaks_seed2.md
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.density import DensityModel
from torchrl_ndi.density.serialization import load_density
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.metrics import DensitySupportMetrics

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import report_header  # noqa: E402


def ascend(density: DensityModel, x0: torch.Tensor, radius: float, steps: int, lr: float) -> torch.Tensor:
    """``log q`` after Adam ascent from each row of ``x0`` (raw ``(s, a)``), each coordinate within
    ``radius`` of the density's standardisation scale of where it began."""
    scale = density.scale.reshape(-1)
    delta = torch.zeros_like(x0, requires_grad=True)
    opt = torch.optim.Adam([delta], lr=lr)
    obs_dim = density.observation_dim

    def log_q(d: torch.Tensor) -> torch.Tensor:
        x = x0 + d * scale
        return density.log_prob(x[:, :obs_dim], x[:, obs_dim:]).reshape(-1)

    for _ in range(steps):
        opt.zero_grad()
        (-log_q(delta).sum()).backward()
        opt.step()
        with torch.no_grad():
            delta.clamp_(-radius, radius)
    with torch.no_grad():
        return log_q(delta)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--seed", type=int, required=True, help="the demonstrations' seed (the runs' seed)")
    p.add_argument("--num-trajectories", type=int, default=1)
    p.add_argument("--density", action="append", required=True, help="label=path of a saved density (repeat)")
    p.add_argument("--radii", type=float, nargs="+", default=[0.5, 1.0, 2.0])
    p.add_argument("--noises", type=float, nargs="+", default=[0.1, 0.5, 1.0])
    p.add_argument("--steps", type=int, default=200)
    p.add_argument("--lr", type=float, default=0.05)
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    demos = expert_demonstrations(args.env, seed=args.seed, num_trajectories=args.num_trajectories)
    obs, act = demos["observation"], demos["action"]
    x0 = torch.cat([obs, act], -1)
    rows = []
    for entry in args.density:
        label, _, path = entry.partition("=")
        density = load_density(path).eval().requires_grad_(False)
        support = DensitySupportMetrics.from_demonstrations(density, demos)
        z = lambda lq: (lq.double() - support.center) / support.spread  # noqa: E731
        g = torch.Generator().manual_seed(0)
        noisy = []
        for noise in args.noises:
            with density.scoring():
                xn = x0 + noise * density.scale.reshape(-1) * torch.randn(x0.shape, generator=g)
                noisy.append(float(z(density.log_prob(xn[:, :obs.shape[-1]], xn[:, obs.shape[-1]:]).reshape(-1)).median()))
        peaks = []
        for radius in args.radii:
            lq = ascend(density, x0, radius, args.steps, args.lr)
            peaks.append((float(z(lq).median()), float(z(lq).max()), float((lq.double() > support.expert_max).double().mean())))
        rows.append((label, path, support, noisy, peaks))
    _, _, header = report_header("Density peaks near the expert's pairs", "ebm_peaks.py", threads=1)
    noise_cols = " | ".join(f"noise {n}" for n in args.noises)
    peak_cols = " | ".join(f"r {r}: median, max, share above" for r in args.radii)
    lines = header + [
        "",
        f"{args.env}, {args.num_trajectories} demonstration(s) of seed {args.seed} ({x0.shape[0]} pairs). z in the expert's "
        "robust spreads from its median; 'share above': the share of ascended pairs above the expert's highest log q. "
        f"Ascent: Adam, lr {args.lr}, {args.steps} steps, each coordinate within r expert stds.",
        "",
        f"| density | spread (nats) | expert's highest z | {noise_cols} | {peak_cols} |",
        "|---|---|---|" + "---|" * (len(args.noises) + len(args.radii)),
    ]
    for label, _, support, noisy, peaks in rows:
        lines.append(f"| {label} | {support.spread:.2f} | {(support.expert_max - support.center) / support.spread:.2f} | "
                     + " | ".join(f"{v:.2f}" for v in noisy) + " | "
                     + " | ".join(f"{a:.2f}, {b:.2f}, {c:.3f}" for a, b, c in peaks) + " |")
    lines += ["", "Densities:", "", *(f"- {label}: `{path}`" for label, path, *_ in rows)]
    atomic_write_text("\n".join(lines) + "\n", args.out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
