"""GAIL and RED parts: losses, gradients where they belong, rewards on replay buffers and envs."""
import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs.utils import check_env_specs

from torchrl_ndi.agents import StateActionMLP
from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.objectives import GAILDiscriminatorLoss, REDPredictorLoss
from torchrl_ndi.training import SaturationStopper, fit_loss_module, split_data
from torchrl_ndi.transforms import DiscriminatorReward, SupportReward, median_sigma

from conftest import make_batch


def _pairs(n, shift=0.0):
    return TensorDict(observation=torch.randn(n, 3) + shift, action=torch.randn(n, 2) + shift, batch_size=[n])


def test_gail_discriminator_loss_decreases_on_separable_data():
    disc = StateActionMLP(3, 2, hidden_sizes=(32, 32))
    loss = GAILDiscriminatorLoss(disc, gradient_penalty=1.0)
    opt = torch.optim.Adam(disc.parameters(), lr=1e-3)
    losses = []
    for _ in range(150):
        batch = _pairs(64)
        batch["expert"] = _pairs(64, shift=3.0)
        out = loss(batch)
        total = out["loss_discriminator"] + out["loss_gradient_penalty"]
        opt.zero_grad()
        total.backward()
        opt.step()
        losses.append(out["loss_discriminator"].item())
    assert losses[-1] < 0.3 * losses[0]
    assert out["expert_accuracy"] > 0.95 and out["policy_accuracy"] > 0.95


def test_gail_gradient_penalty_interpolates_per_sample():
    # a discriminator that is linear in its input: its input-gradient norm is the same
    # everywhere, so the penalty is exactly (||w|| - 1)^2 times the weight
    disc = StateActionMLP(3, 2, hidden_sizes=(4,), activation=torch.nn.Identity)
    loss = GAILDiscriminatorLoss(disc, gradient_penalty=5.0)
    batch = _pairs(16)
    batch["expert"] = _pairs(16, shift=2.0)
    w = disc.net[2].weight @ disc.net[0].weight / disc.scale
    expected = 5.0 * (w.norm() - 1) ** 2
    torch.testing.assert_close(loss(batch)["loss_gradient_penalty"], expected)


def test_discriminator_reward_is_fresh_at_every_sample():
    disc = StateActionMLP(3, 2, hidden_sizes=(8,))
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(32), batch_size=32, transform=DiscriminatorReward(disc))
    rb.extend(make_batch(32))
    first = rb.sample()
    with torch.no_grad():
        for p in disc.parameters():
            p.add_(1.0)  # the discriminator trains ...
    second = rb.sample()  # ... and the same stored transitions are scored anew
    order1, order2 = first["index"].argsort(), second["index"].argsort()
    assert not torch.allclose(first["next", "reward"][order1], second["next", "reward"][order2])
    expected = torch.nn.functional.softplus(disc(second["observation"], second["action"]))
    torch.testing.assert_close(second["next", "reward"], expected.detach())
    logit = DiscriminatorReward(disc, form="logit")(make_batch(4))
    assert logit["next", "reward"].shape == (4, 1)


def test_red_target_gets_no_gradient_and_stays_frozen():
    target = StateActionMLP(3, 2, out_features=8, hidden_sizes=(16,))
    predictor = StateActionMLP(3, 2, out_features=8, hidden_sizes=(16,))
    before = {k: v.clone() for k, v in target.state_dict().items()}
    loss = REDPredictorLoss(predictor, target)
    # even an optimiser over *every* parameter of the loss cannot move the target
    opt = torch.optim.Adam([p for p in loss.parameters() if p.requires_grad], lr=1e-2)
    expert = _pairs(256)
    start = loss(expert)["loss_red"].item()
    for _ in range(200):
        out = loss(expert)
        opt.zero_grad()
        out["loss_red"].backward()
        opt.step()
    assert all(p.grad is None for p in target.parameters())
    for k, v in target.state_dict().items():
        assert torch.equal(v, before[k]), k
    assert out["loss_red"].item() < 0.2 * start


def test_red_support_reward_ranks_expert_above_off_support():
    target = StateActionMLP(3, 2, out_features=8, hidden_sizes=(32,))
    predictor = StateActionMLP(3, 2, out_features=8, hidden_sizes=(32,))
    expert = _pairs(1000)
    for net in (target, predictor):
        net.fit_standardization(expert["observation"], expert["action"])
    train, val = split_data(expert, 0.1, torch.Generator().manual_seed(0))
    fit_loss_module(REDPredictorLoss(predictor, target), train, val, parameters=predictor.parameters(),
                    state_module=predictor, epochs=60, batch_size=128, lr=3e-3, seed=0, progress=False)
    sigma = median_sigma(predictor, target, val["observation"], val["action"])
    reward = SupportReward(predictor, target, sigma=sigma)
    on = reward.term(_pairs(500), None).squeeze(-1)
    off = reward.term(_pairs(500, shift=4.0), None).squeeze(-1)
    assert ((on > 0) & (on <= 1)).all()
    assert (on[:, None] > off[None, :]).float().mean() > 0.95
    with pytest.raises(ValueError, match="sigma"):
        SupportReward(predictor, target, sigma=0.0)


def test_baseline_rewards_on_env_pass_check_env_specs():
    disc = StateActionMLP(2, 2, hidden_sizes=(8,))
    f, f_hat = StateActionMLP(2, 2, out_features=4), StateActionMLP(2, 2, out_features=4)
    for t in (DiscriminatorReward(disc), SupportReward(f_hat, f, sigma=1.0)):
        env = make_env(POINT_REACH_ID).append_transform(t)
        check_env_specs(env)
        assert torch.isfinite(env.rollout(5)["next", "reward"]).all()


def test_baseline_bad_input():
    disc = StateActionMLP(3, 2, hidden_sizes=(8,))
    with pytest.raises(KeyError, match="an expert batch under 'expert'"):
        GAILDiscriminatorLoss(disc)(_pairs(4))
    with pytest.raises(ValueError, match="gradient_penalty"):
        GAILDiscriminatorLoss(disc, gradient_penalty=-1)
    with pytest.raises(ValueError, match="observations of size 3"):
        disc(torch.randn(4, 5), torch.randn(4, 2))
    with pytest.raises(ValueError, match="same output size"):
        REDPredictorLoss(StateActionMLP(3, 2, out_features=4), StateActionMLP(3, 2, out_features=5))


def test_saturation_stopper_counts_episodes_across_batches():
    s = SaturationStopper(window=3, tolerance=0.0)
    done = torch.zeros(10, 1, dtype=torch.bool)
    done[4] = done[9] = True
    for _ in range(4):
        s.add_transitions(torch.ones(10, 1), done)  # two episodes per batch, constant reward
    assert s.saturated
    fresh = SaturationStopper(window=3, tolerance=0.0)
    for i in range(12):
        fresh.add_episode(float(i))  # still improving
    assert not fresh.saturated
    restored = SaturationStopper(window=3, tolerance=0.0)
    restored.load_state_dict(s.state_dict())
    assert restored.saturated
