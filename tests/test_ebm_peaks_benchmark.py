"""benchmarks/ebm_peaks.py: its ascent finds the highest log q a learner can reach within the box it is given."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import torch

from torchrl_ndi.density import DensityModel
from torchrl_ndi.density.base import gaussian_log_prob

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import ebm_peaks  # noqa: E402


class _Gaussian(DensityModel):
    """N(0, I) in standardised units: its mode is the highest log q, and in a box the corner nearest the mode."""

    def log_prob_standardized(self, z: torch.Tensor) -> torch.Tensor:
        return gaussian_log_prob(z, torch.zeros(()), torch.zeros(())).sum(-1)


def test_the_ascent_reaches_the_mode_within_reach_and_the_box_edge_beyond_it():
    density = _Gaussian(2, 1).eval().requires_grad_(False)
    density.fit_standardization(torch.randn(100, 2) * 2.0, torch.randn(100, 1) * 2.0)  # scale about 2 per coordinate
    scale, loc = density.scale.reshape(-1), density.loc.reshape(-1)
    near = loc + 0.5 * scale  # 0.5 std from the mode in every coordinate
    far = loc + 3.0 * scale  # 3 std away
    log_q = ebm_peaks.ascend(density, torch.stack([near, far]), radius=1.0, steps=400, lr=0.05)
    mode = -1.5 * math.log(2 * math.pi) - scale.log().sum().item()
    # within reach the ascent finds the mode; from 3 std, held within 1 std, it stops 2 std out in each coordinate
    assert abs(log_q[0].item() - mode) < 1e-3
    assert abs(log_q[1].item() - (mode - 0.5 * 3 * 2.0**2)) < 1e-2
