"""The density fit's budget in gradient steps (``min_updates``), on short demonstrations."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from torchrl_ndi.density import MADE
from torchrl_ndi.envs import POINT_REACH_ID
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.objectives import DensityNLLLoss
from torchrl_ndi.training import fit_density, make_density_loss


def _pairs(n: int) -> TensorDict:
    g = torch.Generator().manual_seed(0)
    return TensorDict(observation=torch.randn(n, 2, generator=g), action=torch.randn(n, 1, generator=g), batch_size=[n])


@pytest.mark.parametrize("pairs, epochs", [(50, 30), (2000, 5)])
def test_min_updates_raises_the_epochs_only_where_they_fall_short(pairs, epochs):
    # 45 training pairs are one batch of 256 an epoch: 30 epochs give 30 updates, raised to 60;
    # 1800 are 8 batches an epoch: 5 epochs already give 40 >= 30
    result = fit_density(DensityNLLLoss(MADE(2, 1, hidden_sizes=(8, 8))), _pairs(pairs), epochs=epochs,
                         min_updates=60 if pairs == 50 else 30, progress=False)
    assert len(result.train_loss) == (60 if pairs == 50 else epochs)
    assert result.updates == (60 if pairs == 50 else epochs * 8)  # counted optimizer steps, not inferred


def test_min_updates_rejects_a_negative_budget():
    with pytest.raises(ValueError, match="min_updates"):
        fit_density(DensityNLLLoss(MADE(2, 1, hidden_sizes=(8, 8))), _pairs(50), epochs=1, min_updates=-1,
                    progress=False)


def test_an_energy_model_of_one_short_demonstration_points_back_to_the_goal():
    # issue 15 (NDI+EBM levelled at 0.84 on PointReach): one 50-step demonstration is one batch an
    # epoch, so the paper's 200 epochs were 200 updates and the energy near the goal was nearly
    # flat in the action; with the 800 updates of one 1000-step demonstration, the best action
    # just past the goal moves the point back towards it
    demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=1, seed=0)
    torch.manual_seed(0)
    loss = make_density_loss("ebm", 2, 2)  # defaults: 256 x 256, spectral norm
    fit_density(loss, demos, epochs=200, min_updates=800, seed=0, progress=False)
    grid = torch.linspace(-1, 1, 21)
    actions = torch.stack(torch.meshgrid(grid, grid, indexing="ij"), -1).reshape(-1, 2)
    goal = torch.tensor([0.5, 0.5])
    for offset in (torch.tensor([0.1, 0.1]), torch.tensor([0.2, 0.2])):  # overshoots along the approach
        with loss.density.scoring():
            log_q = loss.density.log_prob((goal + offset).expand(len(actions), 2), actions)
        best = actions[log_q.argmax()]
        cosine = torch.nn.functional.cosine_similarity(best, -offset, dim=0)
        assert cosine > 0.7, (offset, best)
