
import pytest
import torch
from tensordict import TensorDict

from torchrl_ndi.density import MADE
from torchrl_ndi.objectives import DensityNLLLoss
from torchrl_ndi.training import fit_density


def _correlated_gaussian(n):
    a = torch.tensor([[1.0, 0.0], [0.9, 0.4]])
    x = torch.randn(n, 2) @ a.T + torch.tensor([2.0, -1.0])
    cov = a @ a.T
    return x, torch.distributions.MultivariateNormal(torch.tensor([2.0, -1.0]), cov)


@pytest.mark.parametrize("num_components", [1, 3])
def test_made_density_integrates_to_one_on_grid(num_components):
    x, _ = _correlated_gaussian(2000)
    made = MADE(1, 1, hidden_sizes=(32, 32), num_components=num_components)
    data = TensorDict(observation=x[:, :1], action=x[:, 1:], batch_size=[2000])
    fit_density(DensityNLLLoss(made), data, epochs=5, lr=1e-3, progress=False)
    # raw space: loc/scale are far from 0/1, so this also checks the Jacobian term
    assert not torch.allclose(made.scale, torch.ones(2))
    lo, hi, n = -8.0, 8.0, 801
    g = torch.linspace(lo, hi, n)
    gx, gy = torch.meshgrid(g + 2.0, g - 1.0, indexing="ij")
    with torch.no_grad():
        p = made.log_prob(gx.reshape(-1, 1), gy.reshape(-1, 1)).exp().reshape(n, n)
    h = (hi - lo) / (n - 1)
    mass = torch.trapezoid(torch.trapezoid(p, dx=h, dim=1), dx=h).item()
    assert mass == pytest.approx(1.0, abs=1e-2)


def test_made_obeys_autoregressive_order():
    made = MADE(3, 2, hidden_sizes=(16, 16), num_components=2)
    z = torch.randn(5)

    def params(z):
        mean, log_std, log_w = made.conditionals(z)
        return torch.stack([mean, log_std, log_w], 0)  # [3, D, K]

    jac = torch.autograd.functional.jacobian(params, z)  # [3, D, K, D]
    dep = jac.abs().sum(dim=(0, 2))  # [D_out, D_in]
    d = 5
    for i in range(d):
        for j in range(d):
            if j >= i:
                assert dep[i, j] == 0, f"conditional {i} depends on input {j}"
    # and it does use its past (not a trivially independent model)
    assert dep[d - 1, : d - 1].sum() > 0


def test_made_fit_reaches_true_likelihood():
    x, dist = _correlated_gaussian(4000)
    made = MADE(1, 1, hidden_sizes=(64, 64))
    data = TensorDict(observation=x[:, :1], action=x[:, 1:], batch_size=[4000])
    result = fit_density(DensityNLLLoss(made), data, epochs=40, lr=1e-3, progress=False)
    true_nll = -dist.log_prob(x).mean().item()
    assert result.validation_loss[result.best_epoch] == pytest.approx(true_nll, abs=0.1)
    obs, act = made.sample(4000)
    samples = torch.cat([obs, act], -1)
    assert torch.allclose(samples.mean(0), x.mean(0), atol=0.1)
    assert torch.corrcoef(samples.T)[0, 1] == pytest.approx(torch.corrcoef(x.T)[0, 1].item(), abs=0.05)


def test_made_rejects_wrong_sizes_with_clear_error():
    made = MADE(3, 2, hidden_sizes=(8,))
    with pytest.raises(ValueError, match="observations of size 3"):
        made.log_prob(torch.randn(4, 4), torch.randn(4, 2))
    with pytest.raises(ValueError, match="actions of size 2"):
        made.log_prob(torch.randn(4, 3), torch.randn(4, 1))
    with pytest.raises(ValueError, match="batch shapes differ"):
        made.log_prob(torch.randn(4, 3), torch.randn(5, 2))
    with pytest.raises(TypeError, match="floating point"):
        made.log_prob(torch.ones(4, 3, dtype=torch.long), torch.randn(4, 2))
    with pytest.raises(ValueError, match="num_components"):
        MADE(3, 2, num_components=0)


def test_nll_loss_refuses_unnormalised_model():
    from torchrl_ndi.density import EnergyModel

    with pytest.raises(ValueError, match="SlicedScoreMatchingLoss"):
        DensityNLLLoss(EnergyModel(2, 1))


def test_nll_loss_keys_are_configurable():
    made = MADE(2, 1, hidden_sizes=(8,))
    loss = DensityNLLLoss(made)
    loss.set_keys(observation="obs", action=("expert", "act"))
    td = TensorDict({"obs": torch.randn(6, 2), ("expert", "act"): torch.randn(6, 1)}, batch_size=[6])
    assert torch.isfinite(loss(td)["loss_density"])
    with pytest.raises(KeyError, match="set_keys"):
        loss(TensorDict(observation=torch.randn(6, 2), action=torch.randn(6, 1), batch_size=[6]))


def test_fitting_is_repeatable_with_a_seed():
    x, _ = _correlated_gaussian(500)
    data = TensorDict(observation=x[:, :1], action=x[:, 1:], batch_size=[500])
    states = []
    for _ in range(2):
        torch.manual_seed(123)  # initial weights
        made = MADE(1, 1, hidden_sizes=(16,))
        fit_density(DensityNLLLoss(made), data, epochs=3, seed=7, progress=False)
        states.append(made.state_dict())
    for key in states[0]:
        assert torch.equal(states[0][key], states[1][key]), key
