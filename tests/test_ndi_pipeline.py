"""The NDI reward composed with TorchRL's SACLoss, replay buffer and env."""
import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs.utils import check_env_specs

from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.density import MADE
from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.objectives import DensityNLLLoss
from torchrl_ndi.training import fit_density
from torchrl_ndi.transforms import GaussianKernelCritic, density_reward_floor, mi_reward_terms, ndi_reward


def _parts():
    demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=2, seed=0)
    made = MADE(2, 2, hidden_sizes=(32, 32))
    fit_density(DensityNLLLoss(made), demos, epochs=20, lr=1e-3, progress=False)
    critic = GaussianKernelCritic(2)
    critic.fit_standardization(demos["observation"])
    floor = density_reward_floor(made, demos, margin=20.0)
    return made, critic, floor


def test_sac_loss_reads_the_ndi_reward_from_the_replay_buffer():
    made, critic, floor = _parts()
    env = make_env(POINT_REACH_ID, seed=0)
    obs_spec, act_spec = env.observation_spec["observation"], env.action_spec
    actor = make_sac_actor(obs_spec, act_spec, hidden_sizes=(32, 32))
    loss, updater = make_sac_loss(actor, make_sac_qvalue(obs_spec, act_spec, hidden_sizes=(32, 32)),
                                  action_spec=act_spec)
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(1000), batch_size=64,
                                transform=ndi_reward(made, critic, lambda_f=0.005, reward_floor=floor))
    data = env.rollout(200, break_when_any_done=False).reshape(-1)
    rb.extend(data)
    batch = rb.sample()
    # the MI marginals are the transitions written last, in their own units (MIReward's defaults)
    pool = torch.cat([data["observation"], data["next", "observation"]])
    expected = made.log_prob(batch["observation"], batch["action"]).clamp_min(floor) + 0.005 * mi_reward_terms(
        critic, batch["observation"], batch["next", "observation"], gamma=0.99, marginal_states=data["observation"],
        marginal_next_states=data["next", "observation"], standardization=(pool.mean(0), pool.std(0)))
    # absorbing states in relative form: every reward measured from the absorbing one (the floor here)
    torch.testing.assert_close(batch["next", "reward"].squeeze(-1), expected - floor)

    # SACLoss's critic target moves with the reward key the transforms wrote
    raw = batch.clone()
    raw["next", "reward"] = torch.zeros_like(raw["next", "reward"])
    torch.manual_seed(0)
    with_ndi = loss(batch)
    torch.manual_seed(0)
    with_zero = loss(raw)
    assert not torch.allclose(with_ndi["loss_qvalue"], with_zero["loss_qvalue"])
    for key in ("loss_actor", "loss_qvalue", "loss_alpha"):
        assert torch.isfinite(with_ndi[key])
    with_ndi["loss_qvalue"].backward()
    updater.step()


def test_ndi_reward_on_env_passes_check_env_specs():
    made, critic, floor = _parts()
    env = make_env(POINT_REACH_ID).append_transform(ndi_reward(made, critic, reward_floor=floor))
    check_env_specs(env)
    td = env.rollout(30)
    assert torch.isfinite(td["next", "reward"]).all()
    assert (td["next", "reward"] >= 0.0).all()  # clipped at the floor, then measured from it (relative form)


def test_fused_adam_follows_the_reference_update():
    env = make_env(POINT_REACH_ID, seed=0)
    obs_spec, act_spec = env.observation_spec["observation"], env.action_spec
    batches = [env.rollout(64, break_when_any_done=False).reshape(-1) for _ in range(5)]
    params = []
    for impl in ("for-loop", "fused"):
        torch.manual_seed(0)
        actor = make_sac_actor(obs_spec, act_spec, hidden_sizes=(32,))
        loss, target = make_sac_loss(actor, make_sac_qvalue(obs_spec, act_spec, hidden_sizes=(32,)),
                                     action_spec=act_spec)
        from torchrl_ndi.training import SACUpdater

        sac = SACUpdater(loss, target, adam_implementation=impl)
        torch.manual_seed(1)
        for b in batches:
            sac.step(b.clone())
        params.append(torch.cat([p.detach().reshape(-1) for p in actor.parameters()]))
    torch.testing.assert_close(params[0], params[1], rtol=1e-4, atol=1e-5)


def test_ndi_reward_can_measure_the_mi_term_in_the_experts_units():
    # mi_standardization="critic": the kernel sees states in the units the critic was fitted to (the
    # expert's), not in the recent policy's own spread
    made, critic, floor = _parts()
    data = make_env(POINT_REACH_ID, seed=0).rollout(200, break_when_any_done=False).reshape(-1)
    rewards = {}
    for units in ("auto", "critic"):
        rb = TensorDictReplayBuffer(storage=LazyTensorStorage(1000), batch_size=64, transform=ndi_reward(
            made, critic, lambda_f=1.0, reward_floor=floor, mi_standardization=units, cache_density_reward=False))
        rb.extend(data)
        torch.manual_seed(0)
        rewards[units] = rb.sample()
    batch = rewards["critic"]
    expected = made.log_prob(batch["observation"], batch["action"]).clamp_min(floor) + mi_reward_terms(
        critic, batch["observation"], batch["next", "observation"], gamma=0.99, marginal_states=data["observation"],
        marginal_next_states=data["next", "observation"])
    torch.testing.assert_close(batch["next", "reward"].squeeze(-1), expected - floor)
    assert not torch.allclose(rewards["auto"]["next", "reward"], batch["next", "reward"])
