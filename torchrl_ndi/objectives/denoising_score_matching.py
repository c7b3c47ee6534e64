"""Denoising score matching (Vincent, 2011) for energy-based density models: the EBM's smoothed fit."""
from __future__ import annotations

import math

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import dispatch

from torchrl_ndi.density.base import DensityModel
from torchrl_ndi.objectives.state_action_loss import StateActionLoss

__all__ = ["DenoisingScoreMatchingLoss"]


class DenoisingScoreMatchingLoss(StateActionLoss):
    """Denoising score matching of a density model at one noise level, on standardised ``(s, a)``.

    Each expert pair ``z`` (standardised) is perturbed to ``z' = z + sigma * eps`` with
    ``eps ~ N(0, I)``. The model's score at ``z'`` is regressed on the score of the noise kernel,
    ``-(z' - z) / sigma^2``:
    ``E ||sigma * s(z') + eps||^2 / 2`` (the ``sigma^2``-weighted form of Vincent, "A Connection
    Between Score Matching and Denoising Autoencoders", 2011). Its minimiser is the score of the
    expert's pairs smoothed by ``N(0, sigma^2 I)``.

    Why it is offered beside :class:`~torchrl_ndi.objectives.SlicedScoreMatchingLoss`, the
    phase-1 objective of Kim et al. ("Imitation with Neural Density Models", NeurIPS 2021):
    sliced score matching constrains the score only at the expert's own pairs, and between and
    around them the fitted energy is free. On Hopper-v5 from one demonstration, gradient ascent
    on such a fit's ``log q``, each coordinate kept within 1 expert std of an expert pair, reached
    25 and 37 robust spreads above the expert's median (two seeds), whose highest pair is at
    0.7, and learners found and farmed such peaks (``benchmarks/ebm_peaks.py``,
    ``benchmarks/results/ebm_peaks_seed*.md``, ``docs/source/design.rst``). Here the score is
    fitted wherever the noise puts ``z'``, so near the support the energy has the smoothed
    data's shape: at ``sigma = 0.3`` the same ascent stayed within 0.15 spreads of the expert's
    highest pair (MADE's maximum-likelihood fit: 0.35 above its expert's). NEAR (Diwan et al.,
    ICLR 2025) learns such noise-conditioned energies for imitation rewards and anneals the
    noise; this loss fits one level.

    Args:
        density: the model to fit (typically :class:`~torchrl_ndi.density.EnergyModel`).

    Keyword Args:
        noise_std: ``sigma``, in the standardised units (expert standard deviations per
            dimension). Default ``0.3``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.density import EnergyModel
        >>> from torchrl_ndi.objectives import DenoisingScoreMatchingLoss
        >>> loss = DenoisingScoreMatchingLoss(EnergyModel(3, 1, hidden_sizes=(16, 16)), noise_std=0.3)
        >>> data = TensorDict(observation=torch.randn(8, 3), action=torch.randn(8, 1), batch_size=[8])
        >>> loss(data)["loss_dsm"].requires_grad
        True
    """

    out_keys = ["loss_dsm"]

    def __init__(self, density: DensityModel, *, noise_std: float = 0.3) -> None:
        super().__init__()
        if not isinstance(density, DensityModel):
            raise TypeError(f"density must be a DensityModel, got {type(density).__name__}.")
        if not (isinstance(noise_std, (int, float)) and math.isfinite(noise_std) and noise_std > 0):
            raise ValueError(f"noise_std must be a finite number > 0 (expert standard deviations), got {noise_std!r}.")
        self.density = density
        self.noise_std = float(noise_std)

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        observation, action = self.read_pairs(tensordict)
        z = self.density.standardize(observation, action).detach()
        eps = torch.randn_like(z)
        noisy = (z + self.noise_std * eps).requires_grad_(True)
        log_q = self.density.log_prob_standardized(noisy)
        (score,) = torch.autograd.grad(log_q.sum(), noisy, create_graph=True)
        loss = 0.5 * ((self.noise_std * score + eps) ** 2).sum(-1).mean()
        return TensorDict({"loss_dsm": loss}, batch_size=[])

    def extra_repr(self) -> str:
        return f"noise_std={self.noise_std}"
