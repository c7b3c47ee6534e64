"""Observation standardisation inside a policy or critic network."""
from __future__ import annotations

import torch
from torch import nn

__all__ = ["Standardizer"]


class Standardizer(nn.Module):
    """``(x - loc) / scale`` with ``loc`` and ``scale`` saved as buffers.

    Prepended to a network by :func:`~torchrl_ndi.agents.make_sac_actor` when observation
    statistics are given: the appendix of Kim et al. (NeurIPS 2021) reports that
    standardising observations "drastically" improves behavioural cloning.

    Args:
        loc: per-feature mean.
        scale: per-feature std (floored at ``min_scale``).
        min_scale: floor of ``scale``. Default ``1e-3``.
    """

    def __init__(self, loc: torch.Tensor, scale: torch.Tensor, *, min_scale: float = 1e-3) -> None:
        super().__init__()
        if loc.shape != scale.shape or loc.ndim != 1:
            raise ValueError(f"loc and scale must be 1-D of equal shape, got {tuple(loc.shape)} and {tuple(scale.shape)}.")
        self.register_buffer("loc", loc.detach().clone().float())
        self.register_buffer("scale", scale.detach().clone().float().clamp_min(min_scale))

    @classmethod
    def from_data(cls, x: torch.Tensor, **kwargs) -> Standardizer:
        """Statistics of ``x`` (shape ``[N, D]``)."""
        if x.ndim != 2 or x.shape[0] < 2:
            raise ValueError(f"Standardizer.from_data needs a [N >= 2, D] tensor, got {tuple(x.shape)}.")
        return cls(x.mean(0), x.std(0), **kwargs)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.loc) / self.scale
