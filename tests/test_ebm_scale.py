"""The energy model, fitted with its documented defaults, learns a score of the right size."""
from __future__ import annotations

import torch
from tensordict import TensorDict

from torchrl_ndi.density import EnergyModel
from torchrl_ndi.objectives import SlicedScoreMatchingLoss
from torchrl_ndi.training import fit_density

MEAN = torch.tensor([1.0, -1.0])
COV = torch.tensor([[1.0, 0.5], [0.5, 0.5]])


def _gaussian(n: int, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    return MEAN + torch.randn(n, 2, generator=g) @ torch.linalg.cholesky(COV).T


def test_default_ebm_score_magnitude_on_a_gaussian():
    # issue 15: with the paper's lr for every parameter, the output gain stayed near 1 and the
    # learned score had about 0.2 of the true magnitude; the gain's own rate fixes the scale
    torch.manual_seed(0)
    x = _gaussian(2000, seed=0)
    ebm = EnergyModel(1, 1)  # defaults: 256 x 256 tanh, spectral norm
    fit_density(SlicedScoreMatchingLoss(ebm), TensorDict(observation=x[:, :1], action=x[:, 1:], batch_size=[2000]),
                progress=False)  # defaults: Adam 1e-4 (gain 1e-2), batch 256, 200 epochs
    test = _gaussian(500, seed=1).requires_grad_(True)
    (score,) = torch.autograd.grad(ebm.log_prob(test[:, :1], test[:, 1:]).sum(), test)
    true = -(test - MEAN) @ torch.linalg.inv(COV)
    ratio = (score.norm(dim=1).mean() / true.norm(dim=1).mean()).item()
    cosine = torch.nn.functional.cosine_similarity(score, true, dim=1).mean().item()
    assert 0.8 <= ratio <= 1.2, ratio
    assert cosine > 0.95, cosine


def test_gain_has_its_own_learning_rate():
    ebm = EnergyModel(2, 1, hidden_sizes=(8,))
    assert [p.numel() for p in ebm.sharpness_parameters()] == [1]
    assert EnergyModel(2, 1, hidden_sizes=(8,), spectral_norm=False).sharpness_parameters() == []
