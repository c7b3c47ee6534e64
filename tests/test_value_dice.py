"""ValueDICE: the saddle-point loss, its absorbing states, its regularisers and its behaviour policy."""
import math

import pytest
import torch
from torchrl.data import Bounded
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_ndi.agents import StateActionMLP, make_gaussian_exploration_policy, make_sac_actor, orthogonal_init_
from torchrl_ndi.objectives import ValueDICELoss, orthogonal_regularization

from conftest import make_batch

OBS, ACT = 3, 2


def _actor(hidden=(16,)):
    return make_sac_actor(Bounded(-5, 5, (OBS,)), Bounded(-1, 1, (ACT,)), hidden_sizes=hidden)


def _batch(n=32, *, expert_terminated=None, replay_terminated=None, shift=1.0):
    td = make_batch(n, OBS, ACT, terminated=replay_terminated)
    td["expert"] = make_batch(n, OBS, ACT, terminated=expert_terminated)
    td["expert", "observation"] += shift
    td["expert", "next", "observation"] += shift
    return td


def _objective(loss, td, seed=0):
    torch.manual_seed(seed)  # the same reparameterisation noise for every evaluation
    return loss(td)["loss_value_dice"]


def test_one_backward_pass_moves_nu_down_and_the_actor_up_the_objective():
    nu, actor = StateActionMLP(OBS, ACT, hidden_sizes=(16,)), _actor()
    loss = ValueDICELoss(nu, actor, gradient_penalty=0.0, orthogonal_regularization=0.0)
    td = _batch()
    j0 = _objective(loss, td)
    j0.backward()
    nu_grads = [p.grad.clone() for p in nu.parameters()]
    actor_grads = [p.grad.clone() for p in actor.parameters()]
    assert all(torch.isfinite(g).all() for g in nu_grads + actor_grads)
    assert sum(g.abs().sum() for g in actor_grads) > 0
    step = 1e-3
    with torch.no_grad():  # a small descent step of nu alone lowers J ...
        for p, g in zip(nu.parameters(), nu_grads):
            p -= step * g
        j_nu = _objective(loss, td).item()
        for p, g in zip(nu.parameters(), nu_grads):
            p += step * g
        for p, g in zip(actor.parameters(), actor_grads):  # ... the actor's descent step raises it
            p -= step * g
        j_actor = _objective(loss, td).item()
    assert j_nu < j0.item() < j_actor, (j_nu, j0.item(), j_actor)


def test_objective_with_constant_nu_matches_the_absorbing_state_weights():
    nu = StateActionMLP(OBS, ACT, hidden_sizes=(8,), output_bias=False)
    torch.nn.init.zeros_(nu.net[-1].weight)  # nu = 0 everywhere but at the absorbing state
    rr, gamma, b, n, m = 0.1, 0.9, 2.0, 32, 4
    loss = ValueDICELoss(nu, _actor(), gamma=gamma, replay_regularization=rr, gradient_penalty=0.0,
                         replay_absorbing_transitions=10)
    with torch.no_grad():
        loss.nu_absorbing.fill_(b)
    replay_terminated = torch.zeros(n, dtype=torch.bool)
    replay_terminated[:m] = True
    out = loss(_batch(n, replay_terminated=replay_terminated))
    mass = n + 10 * m
    non_linear = math.log((1 - rr) + rr / mass * ((n - m) + m * math.exp(-gamma * b))
                          + rr * 10 * m / mass * math.exp((1 - gamma) * b))
    linear = rr * (m * (-gamma * b) + 10 * m * (1 - gamma) * b) / mass
    torch.testing.assert_close(out["loss_value_dice"], torch.tensor(non_linear - linear))


def test_absorbing_value_is_trained_only_when_episodes_terminate():
    nu, actor = StateActionMLP(OBS, ACT, hidden_sizes=(8,)), _actor()
    loss = ValueDICELoss(nu, actor)
    loss(_batch())["loss_value_dice"].backward()
    assert loss.nu_absorbing.grad is None or loss.nu_absorbing.grad == 0
    loss.zero_grad()
    terminated = torch.zeros(32, dtype=torch.bool)
    terminated[0] = True
    out = loss(_batch(replay_terminated=terminated))
    sum(v for k, v in out.items() if k.startswith("loss_")).backward()
    assert loss.nu_absorbing.grad != 0 and torch.isfinite(loss.nu_absorbing.grad)


def test_gradient_penalty_is_in_nus_standardised_units():
    # a nu linear in its standardised input: the penalty is (||W2 W1|| - 1)^2 whatever the scale
    nu = StateActionMLP(OBS, ACT, hidden_sizes=(4,), activation=torch.nn.Identity)
    nu.fit_standardization(torch.randn(100, OBS) * 5, torch.rand(100, ACT), standardize_action=False)
    assert (nu.scale[:OBS] > 2).all() and (nu.scale[OBS:] == 1).all() and (nu.loc[OBS:] == 0).all()
    loss = ValueDICELoss(nu, _actor(), gradient_penalty=3.0)
    w = nu.net[2].weight @ nu.net[0].weight
    out = loss(_batch())
    torch.testing.assert_close(out["loss_gradient_penalty"], 3.0 * (w.norm() - 1) ** 2)
    # the penalty trains nu only: the actor gets none of its gradient
    out["loss_gradient_penalty"].backward()
    assert all(p.grad is None or (p.grad == 0).all() for p in loss.actor_network.parameters())


def test_orthogonal_regularisation_and_initialisation():
    layer = torch.nn.Linear(2, 2)
    with torch.no_grad():
        layer.weight.copy_(torch.tensor([[1.0, 1.0], [0.0, 1.0]]))  # W W^T = [[2, 1], [1, 1]]
    torch.testing.assert_close(orthogonal_regularization(layer, 1e-4), torch.tensor(2e-4))
    square = orthogonal_init_(torch.nn.Sequential(torch.nn.Linear(8, 8), torch.nn.ReLU(), torch.nn.Linear(8, 8)))
    assert orthogonal_regularization(square, 1.0) < 1e-10
    assert all((m.bias == 0).all() for m in square if isinstance(m, torch.nn.Linear))
    # in the loss, the regulariser's gradient reaches the actor and nothing else
    nu, actor = StateActionMLP(OBS, ACT, hidden_sizes=(8,)), _actor(hidden=(16, 16))
    out = ValueDICELoss(nu, actor, orthogonal_regularization=1e-4)(_batch())
    assert out["loss_orthogonal"] > 0
    out["loss_orthogonal"].backward()
    assert any(p.grad is not None and (p.grad != 0).any() for p in actor.parameters())
    assert all(p.grad is None for p in nu.parameters())
    with pytest.raises(ValueError, match="no nn.Linear"):
        orthogonal_init_(torch.nn.ReLU())


def test_value_dice_bad_input():
    nu, actor = StateActionMLP(OBS, ACT, hidden_sizes=(8,)), _actor()
    loss = ValueDICELoss(nu, actor)
    with pytest.raises(KeyError, match="expert batch under 'expert'"):
        loss(make_batch(8, OBS, ACT))
    td = make_batch(8, OBS, ACT)
    td.batch_size = torch.Size([])  # a root without batch dims can hold batches of two sizes
    td["expert"] = make_batch(6, OBS, ACT)
    with pytest.raises(ValueError, match="same size"):
        loss(td)
    with pytest.raises(ValueError, match="empty expert batch"):
        loss(_batch(0))
    td = _batch(8)
    td["next", "terminated"] = td["next", "terminated"].float()
    with pytest.raises(ValueError, match="must be boolean"):
        loss(td)
    with pytest.raises(ValueError, match="replay_regularization"):
        ValueDICELoss(nu, actor, replay_regularization=1.0)
    with pytest.raises(ValueError, match="gamma"):
        ValueDICELoss(nu, actor, gamma=1.0)
    with pytest.raises(ValueError, match="gradient_penalty"):
        ValueDICELoss(nu, actor, gradient_penalty=-1)


def test_gaussian_exploration_is_the_mode_plus_clipped_noise():
    spec = Bounded(-1, 1, (ACT,))
    actor = make_sac_actor(Bounded(-5, 5, (OBS,)), spec, hidden_sizes=(8,))
    policy = make_gaussian_exploration_policy(actor, spec, sigma=0.1)
    td = make_batch(4000, OBS, ACT).select("observation")
    td["observation"] = td["observation"] * 0.01  # actions near the middle of the bounds
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        mode = actor(td.clone())["action"]
        assert torch.equal(policy(td.clone())["action"], mode)
    with set_exploration_type(ExplorationType.RANDOM):  # what a collector sets
        noisy = policy(td.clone())["action"]
    noise = noisy - mode
    assert (noisy.abs() <= 1).all()
    assert abs(noise.std().item() - 0.1) < 0.01 and abs(noise.mean().item()) < 0.01
    with pytest.raises(ValueError, match="sigma"):
        make_gaussian_exploration_policy(actor, spec, sigma=0.0)


def test_value_dice_updater_steps_both_players_as_the_summed_backward_does():
    from torchrl_ndi.training import ValueDICEUpdater

    def make():
        torch.manual_seed(0)
        actor = make_sac_actor(Bounded(-1, 1, (OBS,)), Bounded(-1, 1, (ACT,)), hidden_sizes=(16,))
        return ValueDICELoss(StateActionMLP(OBS, ACT, hidden_sizes=(16,)), actor)

    batch = _batch()
    by_hand, loss = make(), make()
    nu_opt = torch.optim.Adam(by_hand.nu_parameters(), lr=1e-3)
    actor_opt = torch.optim.Adam(by_hand.actor_network.parameters(), lr=1e-5)
    torch.manual_seed(1)
    out = by_hand(batch.clone())
    sum(v for k, v in out.items() if k.startswith("loss_")).backward()
    nu_opt.step()
    actor_opt.step()
    updater = ValueDICEUpdater(loss, nu_lr=1e-3, actor_lr=1e-5)
    torch.manual_seed(1)
    metrics = updater.step(batch.clone())
    assert not any(v.requires_grad for v in metrics.values())
    before = make()
    for a, b, c in zip(by_hand.parameters(), loss.parameters(), before.parameters()):
        torch.testing.assert_close(a, b)
    # both players moved
    assert any(not torch.equal(a, c) for a, c in zip(loss.nu_network.parameters(), before.nu_network.parameters()))
    assert any(not torch.equal(a, c) for a, c in zip(loss.actor_network.parameters(),
                                                     before.actor_network.parameters()))
    assert sorted(updater.optimizers()) == ["actor_opt", "nu_opt"]
    with pytest.raises(TypeError, match="ValueDICELoss"):
        ValueDICEUpdater(object())
    with pytest.raises(ValueError, match="nu_lr"):
        ValueDICEUpdater(loss, nu_lr=0.0)
