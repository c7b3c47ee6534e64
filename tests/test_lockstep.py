"""Lock-step seeds (issue 20): K SAC learners stacked in one module learn as K runs of their own."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded, LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import SoftUpdate

from torchrl_ndi.agents import LockstepActor, TanhNormalSampler, make_sac_actor, make_sac_loss, make_sac_qvalue
from torchrl_ndi.data import interleave_seeds, make_lockstep_replay_buffer
from torchrl_ndi.objectives import LockstepSACLoss, LockstepSoftUpdate
from torchrl_ndi.training import ReplayBufferState, SACUpdater

OBS, ACT = Bounded(-1, 1, (3,)), Bounded(-2, 2, (2,))  # bounds other than [-1, 1]: the affine map is exercised
NAMES = ("loss_actor", "loss_qvalue", "loss_alpha", "alpha", "entropy")


def _losses(seeds, *, gamma=0.99, layer_norm=False):
    out = []
    for seed in seeds:
        torch.manual_seed(seed)
        actor = make_sac_actor(OBS, ACT, hidden_sizes=(16, 16))
        qvalue = make_sac_qvalue(OBS, ACT, hidden_sizes=(16, 16), layer_norm=layer_norm)
        out.append(make_sac_loss(actor, qvalue, action_spec=ACT, gamma=gamma)[0])
    return out


def _generators(seeds):
    return [torch.Generator().manual_seed(1000 + s) for s in seeds]


def _batch(k, b, seed):
    g = torch.Generator().manual_seed(seed)
    return TensorDict(
        observation=torch.randn(k, b, 3, generator=g), action=torch.rand(k, b, 2, generator=g) * 4 - 2,
        next=TensorDict(observation=torch.randn(k, b, 3, generator=g), reward=torch.randn(k, b, 1, generator=g),
                        terminated=torch.rand(k, b, 1, generator=g) < 0.2,
                        done=torch.zeros(k, b, 1, dtype=torch.bool)),
        batch_size=[k, b])


def _run_alone(loss, generator, batch):
    """``loss`` on ``batch`` with torch's global generator standing in for ``generator`` (a single run's RNG)."""
    torch.default_generator.set_state(generator.get_state())
    out = loss(batch)
    generator.set_state(torch.default_generator.get_state())
    return out


@pytest.mark.parametrize("layer_norm", [False, True])
def test_per_seed_losses_equal_each_runs_own(layer_norm):
    seeds = (3, 5, 8)
    singles = _losses(seeds, layer_norm=layer_norm)
    lockstep = LockstepSACLoss(_losses(seeds, layer_norm=layer_norm), generators=_generators(seeds))
    gens = _generators(seeds)
    batch = _batch(3, 7, 0)
    out = lockstep(batch)
    for k, loss in enumerate(singles):
        ref = _run_alone(loss, gens[k], batch[k].clone())
        for name in NAMES:
            torch.testing.assert_close(out[name][k], ref[name], rtol=1e-5, atol=1e-6)
    # the seeds really differ: different initialisations give different losses
    assert len({round(float(v), 4) for v in out["loss_qvalue"].detach()}) == 3


def _single_updaters(losses):
    return [SACUpdater(loss, SoftUpdate(loss, tau=0.005)) for loss in losses]


def test_updates_step_each_seed_as_its_own_run():
    seeds = (0, 1, 2)
    singles = _losses(seeds)
    updaters = _single_updaters(singles)
    lockstep = LockstepSACLoss(_losses(seeds), generators=_generators(seeds))
    updater = SACUpdater(lockstep, LockstepSoftUpdate(lockstep, tau=0.005))
    gens = _generators(seeds)
    for step in range(15):
        batch = _batch(3, 16, step)
        per_seed = updater.step(batch)
        assert per_seed["loss_qvalue"].shape == (3,)
        for k in range(3):
            torch.default_generator.set_state(gens[k].get_state())
            updaters[k].step(batch[k].clone())
            gens[k].set_state(torch.default_generator.get_state())
    for k, loss in enumerate(singles):
        view = lockstep.copy_seed_to(k, _losses([99])[0])
        for name in ("actor_network_params", "qvalue_network_params", "target_qvalue_network_params"):
            for key, value in getattr(loss, name).items(True, True):
                torch.testing.assert_close(getattr(view, name).get(key).data, value.data, rtol=0, atol=1e-6)
        torch.testing.assert_close(view.log_alpha.data, loss.log_alpha.data, rtol=0, atol=1e-7)
        assert float(loss.log_alpha) != 0.0  # the temperature did move


def test_a_seed_learns_the_same_whichever_seeds_share_its_process():
    def run(seeds, batches):
        loss = LockstepSACLoss(_losses(seeds), generators=_generators(seeds))
        updater = SACUpdater(loss, LockstepSoftUpdate(loss, tau=0.005))
        for batch in batches:
            updater.step(batch)
        return loss

    batches = [_batch(3, 16, step) for step in range(8)]
    group = run((4, 7, 9), batches)
    alone = run((7,), [b[1:2].clone() for b in batches])
    for key, value in alone.actor_network_params.items(True, True):
        torch.testing.assert_close(group.actor_network_params[1].get(key).data, value[0].data, rtol=0, atol=1e-6)


def test_copy_seed_roundtrip_and_the_copied_actor_is_that_seeds_policy():
    lockstep = LockstepSACLoss(_losses((0, 1)))
    target = _losses([5])[0]
    lockstep.copy_seed_to(1, target)
    obs = torch.randn(4, 3)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        target.actor_network(TensorDict(observation=obs, batch_size=[4]))
    loc, _ = lockstep.actor_loc_scale(obs.expand(2, 4, 3))
    single_loc = target.actor_network.module[0](TensorDict(observation=obs, batch_size=[4]))["loc"]
    torch.testing.assert_close(loc[1], single_loc)
    assert not torch.allclose(loc[0], single_loc)
    fresh = _losses([6])[0]
    lockstep.copy_seed_from(0, fresh)
    loc_after, _ = lockstep.actor_loc_scale(obs.expand(2, 4, 3))
    torch.testing.assert_close(loc_after[0], fresh.actor_network.module[0](TensorDict(observation=obs, batch_size=[4]))["loc"])
    torch.testing.assert_close(loc_after[1], loc[1])
    with pytest.raises(IndexError, match="outside 0..1"):
        lockstep.copy_seed_to(2, target)


def test_mismatched_seeds_and_bad_batches_are_refused():
    with pytest.raises(ValueError, match="gamma"):
        LockstepSACLoss([*_losses([0]), *_losses([1], gamma=0.9)])
    with pytest.raises(ValueError, match="same networks"):
        torch.manual_seed(0)
        other = make_sac_loss(make_sac_actor(OBS, ACT, hidden_sizes=(8,)), make_sac_qvalue(OBS, ACT, hidden_sizes=(8,)),
                              action_spec=ACT)[0]
        LockstepSACLoss([*_losses([0]), other])
    with pytest.raises(ValueError, match="One torch.Generator per seed"):
        LockstepSACLoss(_losses([0, 1]), generators=_generators([0]))
    with pytest.raises(ValueError, match=r"\[K=2, B\] batch"):
        LockstepSACLoss(_losses([0, 1]))(_batch(3, 4, 0))


def test_actor_draws_each_seeds_action_from_its_own_generator():
    seeds = (2, 3)
    lockstep = LockstepSACLoss(_losses(seeds), generators=_generators(seeds))
    policy = LockstepActor(lockstep, ACT)
    obs = torch.randn(2, 3)
    with set_exploration_type(ExplorationType.RANDOM):
        action = policy(TensorDict(observation=obs, batch_size=[2]))["action"]
        for k, loss in enumerate(_losses(seeds)):
            torch.default_generator.set_state(_generators(seeds)[k].get_state())
            ref = TanhNormalSampler(loss.actor_network)(TensorDict(observation=obs[k:k + 1], batch_size=[1]))["action"]
            torch.testing.assert_close(action[k], ref[0])
        policy.uniform = True
        uniform = torch.stack([policy(TensorDict(observation=obs, batch_size=[2]))["action"] for _ in range(2000)])
    assert bool((uniform.abs() <= 2).all())
    # uniform on [-2, 2]: mean 0, std 4 / sqrt(12) = 1.155, and the two seeds' draws differ
    assert uniform.mean().abs() < 0.1 and (uniform.std() - 1.155).abs() < 0.05
    assert not torch.allclose(uniform[:, 0], uniform[:, 1])
    with pytest.raises(RuntimeError, match="copy_seed_to"):
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            policy(TensorDict(observation=obs, batch_size=[2]))


def _seed_rows(k, n, start=0):
    """``[k, n]`` transitions whose entries say whose they are: seed index and step."""
    return TensorDict(seed=torch.arange(k).unsqueeze(1).expand(k, n).clone(),
                      step=torch.arange(start, start + n).expand(k, n).clone(), batch_size=[k, n])


def test_buffer_samples_each_seed_from_its_own_rows_uniformly():
    rb = make_lockstep_replay_buffer(num_seeds=3, capacity=50, batch_size=64, generators=_generators((0, 1, 2)))
    rb.extend(interleave_seeds(_seed_rows(3, 20), 3))
    counts = torch.zeros(3, 20)
    for _ in range(100):
        batch = rb.sample().reshape(3, 64)
        assert bool((batch["seed"] == torch.arange(3).unsqueeze(1)).all())
        for k in range(3):
            counts[k] += torch.bincount(batch["step"][k], minlength=20)
    # 6400 draws per seed over 20 rows: 320 expected per row; a chi-square of 19 dof stays below 50 (p < 1e-4)
    chi2 = ((counts - 320) ** 2 / 320).sum(1)
    assert bool((chi2 < 50).all()), chi2
    # past the capacity the oldest rows go, seed by seed
    rb.extend(interleave_seeds(_seed_rows(3, 40, start=20), 3))
    batch = rb.sample().reshape(3, 64)
    assert len(rb) == 150 and bool((batch["step"] >= 10).all())
    assert bool((batch["seed"] == torch.arange(3).unsqueeze(1)).all())


def test_buffer_draws_do_not_depend_on_the_other_seeds_and_resume(tmp_path):
    group = make_lockstep_replay_buffer(num_seeds=3, capacity=100, batch_size=8, generators=_generators((4, 5, 6)))
    group.extend(interleave_seeds(_seed_rows(3, 30), 3))
    alone = make_lockstep_replay_buffer(num_seeds=1, capacity=100, batch_size=8, generators=_generators((5,)))
    alone.extend(interleave_seeds(_seed_rows(1, 30), 1))
    for _ in range(3):
        assert torch.equal(group.sample().reshape(3, 8)["step"][1], alone.sample()["step"])
    # a checkpoint of the buffer (rows, cursor, and the generators' states) continues the same draws
    state = ReplayBufferState(group, directory=tmp_path)
    saved = {"rows": state.state_dict(), "sampler": group.sampler.state_dict()}
    expected = [group.sample()["step"] for _ in range(3)]
    restored = make_lockstep_replay_buffer(num_seeds=3, capacity=100, batch_size=8, generators=_generators((0, 0, 0)))
    ReplayBufferState(restored, directory=tmp_path).load_state_dict(saved["rows"])
    restored.sampler.load_state_dict(saved["sampler"])
    assert [restored.sample()["step"].tolist() for _ in range(3)] == [e.tolist() for e in expected]


def test_buffer_refuses_data_not_laid_out_per_seed():
    with pytest.raises(ValueError, match=r"\[K=3, n\]"):
        interleave_seeds(_seed_rows(2, 5), 3)
    rb = make_lockstep_replay_buffer(num_seeds=2, capacity=10, batch_size=4)
    rb.extend(TensorDict(seed=torch.zeros(3, dtype=torch.long), batch_size=[3]))  # not interleaved: 3 rows for 2 seeds
    with pytest.raises(ValueError, match="interleave_seeds"):
        rb.sample()


def test_plain_buffer_and_lockstep_buffer_hold_the_same_rows_per_seed():
    """Seed k's rows in the lock-step buffer are what a single run's TorchRL buffer would hold."""
    data = _seed_rows(2, 12)
    rb = make_lockstep_replay_buffer(num_seeds=2, capacity=8, batch_size=4)
    rb.extend(interleave_seeds(data[:, :5], 2))
    rb.extend(interleave_seeds(data[:, 5:], 2))
    single = TensorDictReplayBuffer(storage=LazyTensorStorage(8), batch_size=4)
    single.extend(data[1, :5])
    single.extend(data[1, 5:])
    stored = rb.storage[:len(rb)].reshape(-1, 2)[:, 1]
    assert sorted(stored["step"].tolist()) == sorted(single.storage[:len(single)]["step"].tolist())


def test_per_seed_transform_gives_each_seed_its_own_reward():
    import copy

    from torchrl_ndi.density import MADE
    from torchrl_ndi.transforms import GaussianKernelCritic, PerSeedTransform, ndi_reward

    def reward(seed):
        torch.manual_seed(seed)
        return ndi_reward(MADE(3, 2, hidden_sizes=(8, 8)), GaussianKernelCritic(3), lambda_f=0.5, reward_floor=-50.0)

    rewards = [reward(0), reward(1)]
    alone = [copy.deepcopy(r) for r in rewards]  # the same transforms, to score each seed's rows by themselves
    g = torch.Generator().manual_seed(0)

    def rows(n):
        return TensorDict(observation=torch.randn(2, n, 3, generator=g), action=torch.rand(2, n, 2, generator=g),
                          next=TensorDict(observation=torch.randn(2, n, 3, generator=g), reward=torch.zeros(2, n, 1),
                                          terminated=torch.rand(2, n, 1, generator=g) < 0.1,
                                          done=torch.zeros(2, n, 1, dtype=torch.bool)), batch_size=[2, n])

    rb = make_lockstep_replay_buffer(num_seeds=2, capacity=100, batch_size=16, transform=PerSeedTransform(rewards))
    for _ in range(3):
        data = rows(20)
        rb.extend(interleave_seeds(data, 2))
        for k in range(2):
            alone[k].inv(data[k].clone())  # the same writes: the density cache and the MI memory
    batch = rb.sample().reshape(2, 16)
    for k in range(2):
        raw = rb.storage[batch["index"][k]].clone()
        expected = alone[k](raw)["next", "reward"]
        torch.testing.assert_close(batch["next", "reward"][k], expected)
    assert not torch.allclose(batch["next", "reward"][0], batch["next", "reward"][1])
    with pytest.raises(ValueError, match="interleave_seeds"):
        PerSeedTransform(rewards)(TensorDict(observation=torch.zeros(3, 3), batch_size=[3]))


def _ndi_rewards(seeds):
    from torchrl_ndi.density import MADE
    from torchrl_ndi.transforms import GaussianKernelCritic, ndi_reward

    rewards = []
    for seed in seeds:
        torch.manual_seed(seed)
        rewards.append(ndi_reward(MADE(3, 2, hidden_sizes=(8, 8)), GaussianKernelCritic(3), lambda_f=0.5,
                                  reward_floor=-50.0))
    return rewards


def _transitions(shape, seed, *, shift=0.0):
    g = torch.Generator().manual_seed(seed)
    return TensorDict(observation=torch.randn(*shape, 3, generator=g) + shift,
                      action=torch.rand(*shape, 2, generator=g) * 2 - 1,
                      next=TensorDict(observation=torch.randn(*shape, 3, generator=g),
                                      reward=torch.full((*shape, 1), 1e6),  # the expert's own reward: never used
                                      terminated=torch.rand(*shape, 1, generator=g) < 0.1,
                                      done=torch.zeros(*shape, 1, dtype=torch.bool)), batch_size=shape)


def _expert_mix(seeds, demos, fraction=0.25):
    import copy

    from torchrl_ndi.data import LockstepExpertReplayMix
    from torchrl_ndi.transforms import PerSeedTransform

    rewards = _ndi_rewards(seeds)
    alone = [copy.deepcopy(r) for r in rewards]
    rb = make_lockstep_replay_buffer(num_seeds=len(seeds), capacity=100, batch_size=16,
                                     generators=_generators(seeds), transform=PerSeedTransform(rewards))
    data = torch.stack([_transitions((20,), 100 + s, shift=2.0) for s in seeds])
    rb.extend(interleave_seeds(data, len(seeds)))
    for k in range(len(seeds)):
        alone[k].inv(data[k].clone())  # each seed's own writes, to score its rows by themselves
    return LockstepExpertReplayMix(rb, demos, fraction=fraction), alone


def test_lockstep_expert_replay_gives_each_seed_its_own_demonstrations_scored_by_its_own_reward():
    seeds = (0, 1)
    demos = [_transitions((30,), 10 + s) for s in seeds]
    mix, alone = _expert_mix(seeds, demos)
    batch = mix.sample()
    assert batch.shape == (2, 16)
    assert batch["is_expert"].sum(1).tolist() == [4, 4] and not bool(batch["is_expert"][:, :12].any())
    for k in seeds:
        expert = batch[k][batch["is_expert"][k]]
        # the rows are seed k's demonstrations, and their reward is seed k's NDI reward, not the expert's own
        matches = (expert["observation"].unsqueeze(1) == demos[k]["observation"].unsqueeze(0)).all(-1)
        assert bool(matches.any(1).all())
        rescored = alone[k](expert.exclude(("next", "reward"), "is_expert").clone())["next", "reward"]
        torch.testing.assert_close(expert["next", "reward"], rescored)
        assert bool((expert["next", "reward"].abs() < 1e5).all())
    # seed 1's batches are those it draws alone: the expert draws use its own sampling generator
    alone_mix, _ = _expert_mix((1,), demos[1:])
    group_mix, _ = _expert_mix(seeds, demos)
    for _ in range(3):
        torch.testing.assert_close(group_mix.sample()[1]["observation"], alone_mix.sample()[0]["observation"])


def test_lockstep_expert_replay_refuses_a_plain_buffer_and_a_missing_seed():
    from torchrl_ndi.data import LockstepExpertReplayMix

    plain = TensorDictReplayBuffer(storage=LazyTensorStorage(10), batch_size=4)
    with pytest.raises(TypeError, match="PerSeedSampler"):
        LockstepExpertReplayMix(plain, [_transitions((5,), 0)], fraction=0.5)
    rb = make_lockstep_replay_buffer(num_seeds=2, capacity=10, batch_size=4)
    with pytest.raises(ValueError, match="One demonstration set per seed"):
        LockstepExpertReplayMix(rb, [_transitions((5,), 0)], fraction=0.5)
    with pytest.raises(ValueError, match=r"fraction must be a number in \[0, 1\)"):
        LockstepExpertReplayMix(rb, [_transitions((5,), 0)] * 2, fraction=1.0)
