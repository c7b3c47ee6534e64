import pytest
import torch
from tensordict import TensorDict

from torchrl_ndi.density import EnergyModel
from torchrl_ndi.objectives import SlicedScoreMatchingLoss
from torchrl_ndi.training import fit_density

MEAN = torch.tensor([1.0, -2.0, 0.5])
COV = torch.tensor([[1.0, 0.6, 0.0], [0.6, 1.0, 0.3], [0.0, 0.3, 0.5]])


def _gaussian_data(n):
    dist = torch.distributions.MultivariateNormal(MEAN, COV)
    x = dist.sample((n,))
    return TensorDict(observation=x[:, :2], action=x[:, 2:], batch_size=[n]), dist


@pytest.mark.parametrize("variant,projection", [("ssm_vr", "gaussian"), ("ssm", "rademacher")])
def test_ssm_recovers_gaussian_score(variant, projection):
    data, dist = _gaussian_data(4000)
    ebm = EnergyModel(2, 1, hidden_sizes=(64, 64))
    loss = SlicedScoreMatchingLoss(ebm, variant=variant, projection=projection, num_projections=2)
    fit_density(loss, data, epochs=60, lr=3e-3, batch_size=256, validation_fraction=0.1, progress=False)

    test = dist.sample((500,))
    # true score in raw space: -COV^{-1} (x - mean); the model's score in raw space is its
    # standardised score divided by the standardisation scale
    true_score = -(test - MEAN) @ torch.linalg.inv(COV)
    z = (test - ebm.loc) / ebm.scale
    model_score = ebm.score_standardized(z) / ebm.scale
    rel_err = (model_score - true_score).norm(dim=-1).mean() / true_score.norm(dim=-1).mean()
    assert rel_err < 0.25, f"relative score error {rel_err:.3f}"
    cos = torch.nn.functional.cosine_similarity(model_score, true_score, dim=-1).mean()
    assert cos > 0.95


def test_ebm_energy_ranks_data_above_far_points():
    data, dist = _gaussian_data(2000)
    ebm = EnergyModel(2, 1, hidden_sizes=(32, 32))
    fit_density(SlicedScoreMatchingLoss(ebm), data, epochs=30, lr=3e-3, progress=False)
    near = dist.sample((200,))
    far = near + 6.0
    with torch.no_grad():
        assert (ebm.log_prob(near[:, :2], near[:, 2:]) > ebm.log_prob(far[:, :2], far[:, 2:])).float().mean() > 0.95


def test_ssm_loss_bad_options():
    ebm = EnergyModel(2, 1, hidden_sizes=(8,))
    with pytest.raises(ValueError, match="variant must be one of"):
        SlicedScoreMatchingLoss(ebm, variant="dsm")
    with pytest.raises(ValueError, match="num_projections"):
        SlicedScoreMatchingLoss(ebm, num_projections=0)
    with pytest.raises(TypeError, match="DensityModel"):
        SlicedScoreMatchingLoss(torch.nn.Linear(2, 1))
