"""An energy-based density ``q(s, a) ∝ exp(-E(s, a))`` for NDI+EBM.

Trained by sliced score matching (Song et al., "Sliced Score Matching", UAI 2019), see
:class:`~torchrl_ndi.objectives.SlicedScoreMatchingLoss`; used as the density model of
NDI+EBM in Kim et al., "Imitation with Neural Density Models", NeurIPS 2021.
"""
from __future__ import annotations

import torch
from torch import nn

from torchrl_ndi.density.base import DensityModel
from torchrl_ndi.nn.hidden_sizes import check_hidden_sizes
from torchrl_ndi.density.layers import GainLinear, maybe_spectral_norm

__all__ = ["EnergyModel"]


class EnergyModel(DensityModel):
    """Energy network on standardised ``(s, a)``; ``log q = -E`` up to a constant.

    The normalising constant is unknown (:attr:`is_normalized` is ``False``); it does not
    move the optimum of the RL phase since it shifts every reward by the same amount.

    Defaults follow appendix B of the paper: two hidden layers of 256 tanh units,
    spectral normalisation on every layer. With every layer 1-Lipschitz the score
    ``-grad E`` would be bounded by 1 in standardised units; a learned scalar gain on the
    output (a log-gain, :meth:`sharpness_parameters`) lets the model be as sharp as the data
    needs. :func:`~torchrl_ndi.training.fit_density` fits that one scalar at its own learning
    rate (``gain_lr=1e-2``): at the paper's ``1e-4`` for everything, Adam moves a log-gain by
    at most about ``1e-4`` a step, so over 200 epochs of one demonstration the gain stayed
    at 1.1-1.4 and the learned score on a 2-D Gaussian had 0.15 of the true magnitude, 0.96
    with the gain's own rate (``benchmarks/results/ebm_scale.md``; ``tests/test_ebm_scale.py``
    checks it is within 20 %).

    Args:
        observation_dim: size of the observation.
        action_dim: size of the action.

    Keyword Args:
        hidden_sizes: widths of the hidden layers. Default ``(256, 256)``.
        spectral_norm: spectral normalisation on every layer. Default ``True``.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.density import EnergyModel
        >>> ebm = EnergyModel(3, 2, hidden_sizes=(32, 32))
        >>> ebm.energy(torch.randn(4, 5)).shape
        torch.Size([4])
    """

    is_normalized = False

    def __init__(
        self,
        observation_dim: int,
        action_dim: int,
        *,
        hidden_sizes: tuple[int, ...] = (256, 256),
        spectral_norm: bool = True,
    ) -> None:
        super().__init__(observation_dim, action_dim)
        self.hidden_sizes = check_hidden_sizes(hidden_sizes)
        self.spectral_norm = bool(spectral_norm)
        layers: list[nn.Module] = []
        prev = self.input_dim
        for h in self.hidden_sizes:
            layers += [maybe_spectral_norm(nn.Linear(prev, h), self.spectral_norm), nn.Tanh()]
            prev = h
        out = maybe_spectral_norm(nn.Linear(prev, 1), self.spectral_norm)
        layers.append(GainLinear(out, 1) if self.spectral_norm else out)
        self.net = nn.Sequential(*layers)

    def config(self) -> dict:
        return {
            "observation_dim": self.observation_dim,
            "action_dim": self.action_dim,
            "hidden_sizes": list(self.hidden_sizes),
            "spectral_norm": self.spectral_norm,
        }

    def sharpness_parameters(self) -> list[nn.Parameter]:
        """The output log-gain (with spectral normalisation; none without)."""
        out = self.net[-1]
        return [out.log_gain] if isinstance(out, GainLinear) else []

    def energy(self, z: torch.Tensor) -> torch.Tensor:
        """Energy of standardised inputs, shape ``[..., input_dim]`` -> ``[...]``."""
        return self.net(z).squeeze(-1)

    def log_prob_standardized(self, z: torch.Tensor) -> torch.Tensor:
        return -self.energy(z)

    def score_standardized(self, z: torch.Tensor, *, create_graph: bool = False) -> torch.Tensor:
        """``grad_z log q(z) = -grad_z E(z)`` of standardised inputs."""
        with torch.enable_grad():
            z = z if z.requires_grad else z.detach().requires_grad_(True)
            (grad,) = torch.autograd.grad(self.energy(z).sum(), z, create_graph=create_graph)
        return -grad

    def extra_repr(self) -> str:
        return f"{super().extra_repr()}, hidden_sizes={self.hidden_sizes}, spectral_norm={self.spectral_norm}"
