import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs import Compose
from torchrl.envs.utils import check_env_specs

from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.density import MADE
from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.objectives import DensityNLLLoss
from torchrl_ndi.training import fit_density
from torchrl_ndi.transforms import DensityReward, GaussianKernelCritic, MIReward

from conftest import make_batch


@pytest.fixture(scope="module")
def fitted_made():
    torch.manual_seed(0)
    demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=10, seed=0)
    made = MADE(2, 2, hidden_sizes=(64, 64))
    fit_density(DensityNLLLoss(made), demos, epochs=60, lr=1e-3, progress=False)
    return made


def test_density_reward_ranks_expert_above_random_permutation_test(fitted_made):
    # held-out expert pairs (other demonstrations of the pool) vs a random policy's pairs
    held_out = expert_demonstrations(POINT_REACH_ID, num_trajectories=25, seed=1)[:500]
    env = make_env(POINT_REACH_ID, seed=3)
    random_pairs = torch.cat([env.rollout(50).reshape(-1) for _ in range(10)])
    reward = DensityReward(fitted_made)
    r_expert = reward.reward(held_out["observation"], held_out["action"]).squeeze(-1)
    r_random = reward.reward(random_pairs["observation"], random_pairs["action"]).squeeze(-1)
    observed = r_expert.mean() - r_random.mean()
    pooled = torch.cat([r_expert, r_random])
    g = torch.Generator().manual_seed(0)
    n_perm, n_e = 2000, r_expert.numel()
    diffs = torch.empty(n_perm)
    for i in range(n_perm):
        perm = pooled[torch.randperm(pooled.numel(), generator=g)]
        diffs[i] = perm[:n_e].mean() - perm[n_e:].mean()
    p_value = ((diffs >= observed).sum() + 1) / (n_perm + 1)
    assert observed > 0
    assert p_value < 0.001
    # and per pair: an expert pair beats a random pair most of the time (AUC)
    auc = (r_expert[:, None] > r_random[None, :]).float().mean()
    assert auc > 0.9


def test_density_reward_on_replay_buffer_replace_and_add():
    made = MADE(3, 2, hidden_sizes=(8,))
    batch = make_batch(16)
    batch["next", "reward"] = torch.full((16, 1), 2.0)
    expected = made.log_prob(batch["observation"], batch["action"]).detach().unsqueeze(-1)
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(100), batch_size=16, transform=DensityReward(made))
    rb.extend(batch)
    sample = rb.sample()
    got = DensityReward(made).reward(sample["observation"], sample["action"])
    torch.testing.assert_close(sample["next", "reward"], got)
    # the stored data stays raw
    assert (rb.storage[:16]["next", "reward"] == 2.0).all()

    added = DensityReward(made, mode="add")(batch.clone())
    torch.testing.assert_close(added["next", "reward"], expected + 2.0)
    clipped = DensityReward(made, clip_min=-3.0, clip_max=-2.5, scale=2.0)(batch.clone())
    torch.testing.assert_close(clipped["next", "reward"], 2.0 * expected.clamp(-3.0, -2.5))


def test_density_reward_on_env_passes_check_env_specs(fitted_made):
    env = make_env(POINT_REACH_ID).append_transform(DensityReward(fitted_made))
    check_env_specs(env)
    td = env.rollout(5)
    expected = fitted_made.log_prob(td["observation"], td["action"]).unsqueeze(-1)
    torch.testing.assert_close(td["next", "reward"], expected)
    # a separate key leaves the env reward alone and gets its own spec
    env2 = make_env(POINT_REACH_ID).append_transform(DensityReward(fitted_made, out_key="density_reward"))
    check_env_specs(env2)
    assert "density_reward" in env2.reward_keys
    td2 = env2.rollout(5)
    assert (td2["next", "reward"] < 0).all()  # PointReach's own reward, untouched


def test_compose_on_env_and_replay_buffer_agree(fitted_made):
    critic = GaussianKernelCritic(2)
    t = Compose(DensityReward(fitted_made), MIReward(critic, lambda_f=0.0))
    env = make_env(POINT_REACH_ID).append_transform(t)
    check_env_specs(env)
    td = env.rollout(10)
    again = Compose(DensityReward(fitted_made), MIReward(GaussianKernelCritic(2), lambda_f=0.0))(td.clone())
    torch.testing.assert_close(td["next", "reward"], again["next", "reward"])


def test_density_reward_bad_input():
    made = MADE(3, 2, hidden_sizes=(8,))
    t = DensityReward(made)
    batch = make_batch(4)
    with pytest.raises(KeyError, match="DensityReward reads .*action"):
        t(batch.exclude("action"))
    with pytest.raises(ValueError, match="observations of size 3"):
        t(make_batch(4, obs_dim=5))
    with pytest.raises(KeyError, match="mode='add'"):
        DensityReward(made, mode="add", out_key="nothing_here")(batch)
    with pytest.raises(ValueError, match="clip_min"):
        DensityReward(made, clip_min=1.0, clip_max=0.0)
    with pytest.raises(ValueError):
        DensityReward(made, mode="multiply")
    with pytest.raises(TypeError, match="DensityModel"):
        DensityReward(torch.nn.Linear(3, 1))
    env = make_env(POINT_REACH_ID).append_transform(DensityReward(MADE(3, 2, hidden_sizes=(8,))))
    with pytest.raises(ValueError, match="observations of size 3"):
        env.rollout(2)
