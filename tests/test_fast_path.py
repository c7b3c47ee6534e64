"""The fast SAC path (issue 6) computes what the reference path computes."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import Bounded, LazyTensorStorage, TensorDictReplayBuffer, Unbounded
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import MLP, IndependentNormal, ProbabilisticActor, ValueOperator
from torchrl.objectives import DiscreteSACLoss, SACLoss

from conftest import make_batch
from torchrl_ndi.agents import (
    StateActionMLP,
    TanhNormalSampler,
    default_matmul_dtype,
    make_discrete_sac_actor,
    make_discrete_sac_qvalue,
    make_sac_actor,
    make_sac_loss,
    make_sac_qvalue,
)
from torchrl_ndi.density import MADE
from torchrl_ndi.objectives import FusedSACLoss
from torchrl_ndi.training import Checkpointer, ReplayBufferState, SACUpdater
from torchrl_ndi.transforms import DensityReward, GaussianKernelCritic, MIReward, RewardTermTransform, ndi_reward

OBS, ACT = 5, 2
SAC_KW = dict(num_qvalue_nets=2, loss_function="l2", alpha_init=0.7, target_entropy="auto", delay_qvalue=True,
              fixed_alpha=False)


def _specs(low=-2.0, high=1.0):
    return Unbounded(shape=(OBS,)), Bounded(low, high, shape=(ACT,))


def _losses(matmul_dtype=torch.float32, low=-2.0, high=1.0, layer_norm=False):
    obs, act = _specs(low, high)
    actor = make_sac_actor(obs, act, hidden_sizes=(32, 32))
    qvalue = make_sac_qvalue(obs, act, hidden_sizes=(32, 32), layer_norm=layer_norm)
    ref = SACLoss(actor, qvalue, action_spec=act, **SAC_KW)
    ref.make_value_estimator(gamma=0.99)
    fused = FusedSACLoss(actor, qvalue, action_spec=act, matmul_dtype=matmul_dtype, **SAC_KW)
    fused.make_value_estimator(gamma=0.99)
    fused.load_state_dict(ref.state_dict())  # the same Q-ensemble, targets and temperature
    return ref, fused


def _batch(n=64):
    batch = make_batch(n, OBS, ACT, terminated=torch.rand(n) < 0.25)
    batch["action"] = torch.rand(n, ACT) * 3 - 2
    batch["next", "reward"] = torch.randn(n, 1)
    return batch


def _params(loss):
    return [*loss.actor_network_params.flatten_keys().values(), *loss.qvalue_network_params.flatten_keys().values(),
            loss.log_alpha]


def _grads(loss, batch, key):
    torch.manual_seed(1)
    out = loss(batch.clone())
    grads = torch.autograd.grad(out[key], _params(loss), allow_unused=True)
    return out, [torch.zeros_like(p) if g is None else g for g, p in zip(grads, _params(loss))]


@pytest.mark.parametrize("bounds, layer_norm", [((-2.0, 1.0), False), ((-1.0, 1.0), False), ((-1.0, 1.0), True)])
@pytest.mark.parametrize("key", ["loss_actor", "loss_qvalue", "loss_alpha"])
def test_fused_float32_equals_sacloss_values_and_gradients(key, bounds, layer_norm):
    ref, fused = _losses(torch.float32, *bounds, layer_norm=layer_norm)
    batch = _batch()
    out_ref, g_ref = _grads(ref, batch, key)
    out_fused, g_fused = _grads(fused, batch, key)
    assert torch.allclose(out_ref[key], out_fused[key], rtol=1e-5, atol=1e-5)
    assert torch.allclose(out_ref["entropy"], out_fused["entropy"], rtol=1e-5, atol=1e-5)
    for a, b in zip(g_ref, g_fused):
        assert torch.allclose(a, b, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("reduction", ["mean", "sum"])
def test_fused_equals_sacloss_under_priority_weights_and_reductions(reduction):
    """The reductions FusedSACLoss owns (on SACLoss's public attributes) give SACLoss's numbers."""
    ref, fused = _losses()
    for loss in (ref, fused):
        loss.reduction = reduction
    batch = _batch()
    batch["priority_weight"] = torch.rand(batch.shape[0]) + 0.1
    for key in ("loss_actor", "loss_qvalue", "loss_alpha"):
        out_ref, _ = _grads(ref, batch, key)
        out_fused, _ = _grads(fused, batch, key)
        assert torch.allclose(out_ref[key], out_fused[key], rtol=1e-5, atol=1e-5), key


def test_fused_refuses_a_loss_mask_it_would_ignore():
    _, fused = _losses()
    batch = _batch()
    batch["collector", "mask"] = torch.ones(batch.shape[0], dtype=torch.bool)
    with pytest.raises(ValueError, match="loss mask .*collector.*mask"):
        fused(batch)


def test_fused_writes_the_same_td_error_priority():
    ref, fused = _losses()
    batch_ref, batch_fused = _batch(), None
    batch_fused = batch_ref.clone()
    torch.manual_seed(3)
    ref(batch_ref)
    torch.manual_seed(3)
    fused(batch_fused)
    assert torch.allclose(batch_ref["td_error"], batch_fused["td_error"], atol=1e-5)


def test_bfloat16_matmuls_stay_close_to_float32():
    _, fused32 = _losses(torch.float32)
    _, fused16 = _losses(torch.bfloat16)
    fused16.load_state_dict(fused32.state_dict())
    batch = _batch(256)
    for key in ("loss_actor", "loss_qvalue", "loss_alpha"):
        out32, g32 = _grads(fused32, batch, key)
        out16, g16 = _grads(fused16, batch, key)
        assert abs(out32[key] - out16[key]) <= 0.02 * abs(out32[key]) + 0.02
        for a, b in zip(g32, g16):
            if a.abs().max() > 0:  # bfloat16 keeps ~3 significant digits: gradients agree to a few percent
                assert (a - b).norm() <= 0.05 * a.norm() + 1e-4


def test_fused_rejects_networks_it_cannot_compute():
    obs, act = _specs()
    actor = make_sac_actor(obs, act, hidden_sizes=(8,))

    class Odd(nn.Module):
        def __init__(self):
            super().__init__()
            self.net = nn.GRUCell(OBS + ACT, 1)

        def forward(self, o, a):
            return self.net(torch.cat([o, a], -1))

    with pytest.raises(ValueError, match="MLP.*SACLoss"):
        FusedSACLoss(actor, ValueOperator(Odd(), in_keys=["observation", "action"]), action_spec=act, **SAC_KW)
    with pytest.raises(ValueError, match="TanhNormal.*SACLoss"):
        backbone = nn.Sequential(MLP(in_features=OBS, out_features=2 * ACT, num_cells=[8]), NormalParamExtractor())
        normal_actor = ProbabilisticActor(TensorDictModule(backbone, ["observation"], ["loc", "scale"]),
                                          in_keys=["loc", "scale"], spec=act, distribution_class=IndependentNormal)
        FusedSACLoss(normal_actor, make_sac_qvalue(obs, act, hidden_sizes=(8,)), action_spec=act, **SAC_KW)
    with pytest.raises(ValueError, match="matmul_dtype"):
        FusedSACLoss(actor, make_sac_qvalue(obs, act, hidden_sizes=(8,)), action_spec=act,
                     matmul_dtype=torch.float16, **SAC_KW)


def test_make_sac_loss_switches_and_their_errors():
    obs, act = _specs()
    actor, qvalue = make_sac_actor(obs, act, hidden_sizes=(8,)), make_sac_qvalue(obs, act, hidden_sizes=(8,))
    assert type(make_sac_loss(actor, qvalue, action_spec=act)[0]) is FusedSACLoss
    assert type(make_sac_loss(actor, qvalue, action_spec=act, implementation="torchrl")[0]) is SACLoss
    loss, _ = make_sac_loss(actor, qvalue, action_spec=act, matmul_dtype="float32")
    assert loss.matmul_dtype == torch.float32
    assert make_sac_loss(actor, qvalue, action_spec=act)[0].matmul_dtype == torch.float32  # the default
    assert make_sac_loss(actor, qvalue, action_spec=act, matmul_dtype="auto")[0].matmul_dtype == default_matmul_dtype("cpu")
    with pytest.raises(ValueError, match="implementation"):
        make_sac_loss(actor, qvalue, action_spec=act, implementation="jax")
    with pytest.raises(ValueError, match="only used by implementation='fused'"):
        make_sac_loss(actor, qvalue, action_spec=act, implementation="torchrl", matmul_dtype="bfloat16")
    with pytest.raises(ValueError, match="matmul_dtype must be one of"):
        make_sac_loss(actor, qvalue, action_spec=act, matmul_dtype="half")


def _discrete_loss():
    from torchrl.data import OneHot

    obs = Unbounded(shape=(OBS,))
    spec = OneHot(4)
    loss = DiscreteSACLoss(make_discrete_sac_actor(obs, spec, hidden_sizes=(16,)),
                           make_discrete_sac_qvalue(obs, spec, hidden_sizes=(16,)), action_space=spec,
                           num_actions=4, delay_qvalue=True)
    loss.make_value_estimator(gamma=0.99)
    return loss


@pytest.mark.parametrize("kind", ["torchrl", "fused", "discrete"])
def test_one_backward_of_the_sum_gives_each_optimiser_its_own_loss_gradient(kind):
    if kind == "discrete":
        loss = _discrete_loss()
        batch = make_batch(32, OBS, 4)
        batch["action"] = nn.functional.one_hot(torch.randint(0, 4, (32,)), 4).float()
    else:
        loss = _losses()[0 if kind == "torchrl" else 1]
        batch = _batch()
    groups = {"loss_actor": [*loss.actor_network_params.flatten_keys().values()],
              "loss_qvalue": [*loss.qvalue_network_params.flatten_keys().values()],
              "loss_alpha": [loss.log_alpha]}
    torch.manual_seed(2)
    out = loss(batch.clone())
    own = {k: torch.autograd.grad(out[k], ps, retain_graph=True, allow_unused=True) for k, ps in groups.items()}
    summed = torch.autograd.grad(sum(out[k] for k in groups), [p for ps in groups.values() for p in ps],
                                 allow_unused=True)
    flat_own = [g for k in groups for g in own[k]]
    for a, b in zip(flat_own, summed):
        if a is None:
            assert b is None or not b.any()
        else:
            assert torch.allclose(a, b, atol=1e-6)


def _seeded_small_loss():
    """The same small fused SAC loss (16 hidden units, float32) and target updater at every call."""
    torch.manual_seed(0)
    obs, act = _specs()
    return make_sac_loss(make_sac_actor(obs, act, hidden_sizes=(16,)), make_sac_qvalue(obs, act, hidden_sizes=(16,)),
                         action_spec=act, matmul_dtype="float32")


def test_joint_and_separate_optimiser_layouts_take_the_same_step():
    results = []
    for layout in ("separate", "joint"):
        loss, target = _seeded_small_loss()
        updater = SACUpdater(loss, target, optimizer_layout=layout, actor_lr=1e-3, critic_lr=2e-3, alpha_lr=3e-3)
        torch.manual_seed(5)
        batch = _batch()
        for _ in range(3):
            updater.step(batch.clone())
        results.append(([p.detach().clone() for p in _params(loss)], set(updater.optimizers())))
    (p_sep, names_sep), (p_joint, names_joint) = results
    assert names_sep == {"actor_opt", "critic_opt", "alpha_opt"} and names_joint == {"sac_opt"}
    for a, b in zip(p_sep, p_joint):
        assert torch.allclose(a, b, atol=1e-6)
    with pytest.raises(ValueError, match="optimizer_layout"):
        SACUpdater(loss, target, optimizer_layout="fused")


def test_joint_layout_is_torchrls_group_optimizers():
    """``optimizer_layout="joint"`` is what TorchRL's SAC script builds with ``group_optimizers``
    (one Adam over the three parameter groups, one backward of the summed losses): same steps."""
    from torchrl.objectives import group_optimizers

    results = []
    for way in ("joint", "group_optimizers"):
        loss, target = _seeded_small_loss()
        if way == "joint":
            step = SACUpdater(loss, target, optimizer_layout="joint", actor_lr=1e-3, critic_lr=2e-3,
                              alpha_lr=3e-3).step
        else:
            optimizer = group_optimizers(
                torch.optim.Adam([*loss.actor_network_params.flatten_keys().values()], lr=1e-3, fused=True),
                torch.optim.Adam([*loss.qvalue_network_params.flatten_keys().values()], lr=2e-3, fused=True),
                torch.optim.Adam([loss.log_alpha], lr=3e-3, fused=True))

            def step(batch):
                out = loss(batch)
                (out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]).backward()
                optimizer.step()
                optimizer.zero_grad(set_to_none=True)
                target.step()
        torch.manual_seed(5)
        batch = _batch()
        for _ in range(3):
            step(batch.clone())
        results.append([p.detach().clone() for p in _params(loss)])
    for a, b in zip(*results):
        assert torch.equal(a, b)


@pytest.mark.parametrize("layout", ["separate", "joint"])
def test_restored_optimisers_keep_the_given_learning_rates_and_the_saved_moments(layout, tmp_path):
    obs, act = _specs()

    def updater(**lrs):
        torch.manual_seed(0)
        loss, target = make_sac_loss(make_sac_actor(obs, act, hidden_sizes=(16,)),
                                     make_sac_qvalue(obs, act, hidden_sizes=(16,)), action_spec=act,
                                     matmul_dtype="float32")
        return SACUpdater(loss, target, optimizer_layout=layout, **lrs)

    old = updater(actor_lr=3e-4, critic_lr=3e-4, alpha_lr=3e-4)
    torch.manual_seed(5)
    old.step(_batch())
    Checkpointer(tmp_path / "ckpt.pt").save(old.optimizers(), frames=1)
    new = updater(actor_lr=1e-4, critic_lr=2e-4, alpha_lr=5e-4)
    Checkpointer(tmp_path / "ckpt.pt").restore(new.optimizers())
    lrs = sorted(g["lr"] for opt in new.optimizers().values() for g in opt.param_groups)
    assert lrs == [1e-4, 2e-4, 5e-4]  # the new run's rates, not the checkpoint's 3e-4
    moments = [s["exp_avg"] for opt in new.optimizers().values() for s in opt.state.values()]
    saved_moments = [s["exp_avg"] for opt in old.optimizers().values() for s in opt.state.values()]
    assert len(moments) == len(saved_moments) > 0
    assert all(torch.equal(a, b) for a, b in zip(moments, saved_moments))


def test_sampler_draws_what_the_actor_draws_and_defers_otherwise():
    obs, act = _specs()
    actor = make_sac_actor(obs, act, hidden_sizes=(16,))
    sampler = TanhNormalSampler(actor)
    td = TensorDict(observation=torch.randn(7, OBS), batch_size=[7])
    with set_exploration_type(ExplorationType.RANDOM):
        torch.manual_seed(4)
        a = sampler(td.clone())["action"]
        torch.manual_seed(4)
        b = actor(td.clone())["action"]
    assert torch.allclose(a, b, atol=1e-6)
    assert ((a >= -2) & (a <= 1)).all()
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        assert torch.equal(sampler(td.clone())["action"], actor(td.clone())["action"])
    with pytest.raises(ValueError, match="actor itself"):
        TanhNormalSampler(TensorDictModule(nn.Linear(OBS, ACT), ["observation"], ["action"]))


def _demo_batch(n=200):
    batch = _batch(n)
    batch["next", "reward"] = torch.full((n, 1), 7.0)  # the env's reward: must survive in the buffer
    return batch


def test_cached_density_reward_equals_the_sample_time_one_and_keeps_env_data():
    density = MADE(OBS, ACT, hidden_sizes=(16, 16))
    critic = GaussianKernelCritic(OBS)
    data = _demo_batch()
    sampled = []
    for cache in (False, True):
        rb = TensorDictReplayBuffer(storage=LazyTensorStorage(500), batch_size=64,
                                    transform=ndi_reward(density, critic, reward_floor=-60.0,
                                                         cache_density_reward=cache))
        rb.extend(data)
        torch.manual_seed(0)
        sampled.append(rb.sample())
        stored = rb.storage[:len(rb)]
        assert torch.equal(stored["next", "reward"], data["next", "reward"])  # env reward kept
        assert (("next", "density_reward") in stored.keys(True)) is cache
    assert ("next", "density_reward") not in data.keys(True)  # the caller's batch is not touched
    assert torch.allclose(sampled[0]["next", "reward"], sampled[1]["next", "reward"], atol=1e-6)


def test_cached_density_reward_survives_a_checkpoint_round_trip():
    density = MADE(OBS, ACT, hidden_sizes=(16, 16))
    transform = DensityReward(density, cache_key=("next", "density_reward"))
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(500), batch_size=32, transform=transform)
    rb.extend(_demo_batch(100))
    state = ReplayBufferState(rb).state_dict()
    fresh = TensorDictReplayBuffer(storage=LazyTensorStorage(500), batch_size=32,
                                   transform=DensityReward(density, cache_key=("next", "density_reward")))
    ReplayBufferState(fresh).load_state_dict(state)
    rows = fresh.storage[:len(fresh)]
    expected = density.log_prob(rows["observation"], rows["action"]).unsqueeze(-1)
    assert torch.allclose(rows["next", "density_reward"], expected, atol=1e-5)


def test_batch_statistics_cannot_be_cached():
    assert DensityReward.per_transition and not MIReward.per_transition
    with pytest.raises(ValueError, match="cannot be cached"):
        RewardTermTransform(in_keys=["observation"], out_key="reward", mode="add", cache_key=("next", "mi"))


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_fused_loss_runs_on_cuda():
    obs, act = _specs()
    actor = make_sac_actor(obs, act, hidden_sizes=(32,), device="cuda")
    qvalue = make_sac_qvalue(obs, act, hidden_sizes=(32,), device="cuda")
    loss, target = make_sac_loss(actor, qvalue, action_spec=act.to("cuda"))
    updater = SACUpdater(loss, target, optimizer_layout="joint")
    out = updater.step(_batch().to("cuda"))
    assert all(torch.isfinite(v).all() for v in out.values())


def test_bfloat16_keeps_large_q_values_precise():
    # Q of about 300 (Hopper's scale): a bfloat16 output would be rounded to steps of 2, the size of a
    # reward; the fused loss keeps output layers in float32, so the TD errors stay within a few hundredths
    _, fused32 = _losses(torch.float32)
    with torch.no_grad():
        fused32.qvalue_network_params["module", "4", "bias"].fill_(300.0)
        fused32.target_qvalue_network_params["module", "4", "bias"].fill_(300.0)
    _, fused16 = _losses(torch.bfloat16)
    fused16.load_state_dict(fused32.state_dict())
    errors, data = [], _batch(256)
    for loss in (fused32, fused16):
        batch = data.clone()
        torch.manual_seed(9)
        loss(batch)
        errors.append(batch["td_error"])
    assert errors[0].mean() > 1.0  # the targets do differ from the predictions
    assert (errors[0] - errors[1]).abs().max() < 0.1


def _nu_pair(**kwargs):
    torch.manual_seed(3)
    nu32 = StateActionMLP(OBS, ACT, hidden_sizes=(64, 64), **kwargs)
    nu16 = StateActionMLP(OBS, ACT, hidden_sizes=(64, 64), matmul_dtype="bfloat16", **kwargs)
    nu16.load_state_dict(nu32.state_dict())  # the same parameters and buffers: checkpoints carry over
    return nu32, nu16


def test_state_action_mlp_bfloat16_hidden_layers_float32_output():
    nu32, nu16 = _nu_pair()
    obs, act = torch.randn(512, OBS) * 3, torch.rand(512, ACT) * 2 - 1
    assert torch.equal(nu32(obs, act), nu32.net((torch.cat([obs, act], -1) - nu32.loc) / nu32.scale))
    y32, y16 = nu32(obs, act), nu16(obs, act)
    assert y16.dtype == torch.float32 and nu16.matmul_dtype == torch.bfloat16
    assert (y32 - y16).abs().max() <= 0.05 * y32.abs().max()
    # a large output (bias 300): the residual nu(x) - gamma nu(x') keeps its precision because the
    # output layer multiplies in float32; a bfloat16 output would round 300 to steps of 2
    with torch.no_grad():
        for net in (nu32, nu16):
            net.net[-1].bias.fill_(300.0)
    nxt = torch.randn(512, OBS) * 3
    r32 = nu32(obs, act) - 0.99 * nu32(nxt, act)
    r16 = nu16(obs, act) - 0.99 * nu16(nxt, act)
    assert (r32 - r16).abs().max() < 0.05
    with pytest.raises(ValueError, match="matmul_dtype must be one of"):
        StateActionMLP(OBS, ACT, matmul_dtype="float16")


def test_value_dice_with_bfloat16_nu_stays_close_to_float32():
    from torchrl_ndi.objectives import ValueDICELoss

    nu32, nu16 = _nu_pair(output_bias=False)
    obs_spec, act_spec = _specs()
    torch.manual_seed(4)
    actor = make_sac_actor(obs_spec, act_spec, hidden_sizes=(32,))

    def batch(n, seed):
        g = torch.Generator().manual_seed(seed)
        nxt = TensorDict(observation=torch.randn(n, OBS, generator=g),
                         terminated=torch.rand(n, 1, generator=g) < 0.05)
        return TensorDict(observation=torch.randn(n, OBS, generator=g), action=torch.rand(n, ACT, generator=g) * 2 - 1,
                          next=nxt, batch_size=[n])

    td = batch(256, 0)
    td["expert"] = batch(256, 1)
    results = []
    for nu in (nu32, nu16):
        loss = ValueDICELoss(nu, actor)
        torch.manual_seed(5)  # the same actions and interpolates in both
        out = loss(td.clone())
        total = sum(v for k, v in out.items() if k.startswith("loss_"))
        grads = torch.autograd.grad(total, [*nu.parameters()])  # includes the penalty's double backward
        results.append(({k: v.detach() for k, v in out.items() if k.startswith("loss_")}, grads))
    (out32, g32), (out16, g16) = results
    for key in out32:
        assert abs(out32[key] - out16[key]) <= 0.02 * abs(out32[key]) + 1e-3, key
    for a, b in zip(g32, g16):
        assert torch.isfinite(b).all()
        assert (a - b).norm() <= 0.05 * a.norm() + 1e-4
