"""The energy model, fitted with its documented defaults (sliced or denoising score matching), learns a score of the right size."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from torchrl_ndi.density import EnergyModel
from torchrl_ndi.objectives import DenoisingScoreMatchingLoss, SlicedScoreMatchingLoss
from torchrl_ndi.training import fit_density, make_density_loss

MEAN = torch.tensor([1.0, -1.0])
COV = torch.tensor([[1.0, 0.5], [0.5, 0.5]])


def _gaussian(n: int, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return MEAN + torch.randn(n, 2, generator=g) @ torch.linalg.cholesky(COV).T


def _fitted_on_the_gaussian(loss_of) -> EnergyModel:
    """An EBM with the default settings fitted to 2000 draws of the Gaussian by ``loss_of(ebm)``."""
    torch.manual_seed(0)
    x = _gaussian(2000, seed=0)
    ebm = EnergyModel(1, 1)  # defaults: 256 x 256 tanh, spectral norm
    fit_density(loss_of(ebm), TensorDict(observation=x[:, :1], action=x[:, 1:], batch_size=[2000]),
                progress=False)  # defaults: Adam 1e-4 (gain 1e-2), batch 256, 200 epochs
    return ebm


def _score_against(ebm: EnergyModel, covariance: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The EBM's score at fresh draws, the score of N(MEAN, covariance) there, and the draws."""
    test = _gaussian(500, seed=1).requires_grad_(True)
    (score,) = torch.autograd.grad(ebm.log_prob(test[:, :1], test[:, 1:]).sum(), test)
    true = -(test - MEAN) @ torch.linalg.inv(covariance)
    ratio = (score.norm(dim=1).mean() / true.norm(dim=1).mean()).item()
    cosine = torch.nn.functional.cosine_similarity(score, true, dim=1).mean().item()
    assert 0.8 <= ratio <= 1.2, ratio
    assert cosine > 0.95, cosine
    return score, true, test


def test_default_ebm_score_magnitude_on_a_gaussian():
    # issue 15: with the paper's lr for every parameter, the output gain stayed near 1 and the
    # learned score had about 0.2 of the true magnitude; the gain's own rate fixes the scale
    _score_against(_fitted_on_the_gaussian(SlicedScoreMatchingLoss), COV)


def test_gain_has_its_own_learning_rate():
    ebm = EnergyModel(2, 1, hidden_sizes=(8,))
    assert [p.numel() for p in ebm.sharpness_parameters()] == [1]
    assert EnergyModel(2, 1, hidden_sizes=(8,), spectral_norm=False).sharpness_parameters() == []


def test_denoising_score_matching_learns_the_smoothed_gaussians_score():
    # denoising score matching at noise sigma (standardised units) fits the score of the data smoothed by
    # N(0, sigma^2 I): in the standardised space, covariance C_z + sigma^2 I; its default settings as the EBM's
    sigma = 0.3
    ebm = _fitted_on_the_gaussian(lambda ebm: DenoisingScoreMatchingLoss(ebm, noise_std=sigma))
    scale = ebm.scale.reshape(-1)  # the fit's standardisation (train split's std per dimension)
    smoothed = COV + torch.diag(scale**2) * sigma**2  # N(0, sigma^2) in standardised units, in raw units
    score, true, test = _score_against(ebm, smoothed)
    # the smoothed score, not the unsmoothed one: the fit is nearer the first
    raw = -(test - MEAN) @ torch.linalg.inv(COV)
    assert (score - true).norm(dim=1).mean() < (score - raw).norm(dim=1).mean()


def test_denoising_score_matching_refuses_a_bad_noise_and_made():
    with pytest.raises(ValueError, match="noise_std"):
        DenoisingScoreMatchingLoss(EnergyModel(1, 1, hidden_sizes=(8,)), noise_std=0.0)
    with pytest.raises(ValueError, match="dsm_noise is for the energy model"):
        make_density_loss("made", 1, 1, hidden_sizes=(8,), dsm_noise=0.3)
    assert type(make_density_loss("ebm", 1, 1, hidden_sizes=(8,), dsm_noise=0.3)).__name__ == "DenoisingScoreMatchingLoss"
