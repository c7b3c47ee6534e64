"""Layers shared by the density models: masked linear maps and spectral normalisation."""
from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F
from torch.nn.utils.parametrizations import spectral_norm

__all__ = ["MaskedLinear", "GainLinear", "maybe_spectral_norm"]


class MaskedLinear(nn.Linear):
    """A linear layer whose weight is multiplied element-wise by a fixed 0/1 mask (MADE)."""

    def __init__(self, in_features: int, out_features: int, mask: torch.Tensor) -> None:
        super().__init__(in_features, out_features)
        if mask.shape != (out_features, in_features):
            raise ValueError(
                f"mask must have shape {(out_features, in_features)}, got {tuple(mask.shape)}."
            )
        self.register_buffer("mask", mask.to(torch.get_default_dtype()))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.linear(x, self.weight * self.mask, self.bias)


class GainLinear(nn.Module):
    """Wraps a linear layer and multiplies its output by a learned per-unit gain.

    Spectral normalisation makes each layer 1-Lipschitz, which caps how steep a density
    can become (the score of an EBM would be bounded by 1 in standardised units). A
    learned gain on the last layer restores the scale while the hidden layers keep the
    smoothness that spectral normalisation buys.
    """

    def __init__(self, linear: nn.Module, out_features: int) -> None:
        super().__init__()
        self.linear = linear
        self.log_gain = nn.Parameter(torch.zeros(out_features))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.linear(x) * self.log_gain.exp()


def maybe_spectral_norm(layer: nn.Linear, enabled: bool) -> nn.Module:
    """Applies :func:`torch.nn.utils.parametrizations.spectral_norm` when ``enabled``."""
    return spectral_norm(layer) if enabled else layer
