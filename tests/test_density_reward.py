import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs import Compose
from torchrl.envs.utils import check_env_specs

from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.data import random_policy_transitions
from torchrl_ndi.density import MADE, DensityModel, load_density, save_density
from torchrl_ndi.density.base import gaussian_log_prob
from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.objectives import DensityNLLLoss
from torchrl_ndi.training import fit_density
from torchrl_ndi.transforms import ABSORBING_MODES, DensityReward, DensityRewardShape, GaussianKernelCritic, MIReward, density_reward_floor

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


def _one_demo_made():
    torch.manual_seed(0)
    demos = expert_demonstrations(POINT_REACH_ID, num_trajectories=1, seed=0)
    made = MADE(2, 2, hidden_sizes=(64, 64))
    fit_density(DensityNLLLoss(made), demos, epochs=100, lr=1e-3, progress=False)
    return made, demos


def test_robust_reward_ranks_expert_above_perturbed_above_random_without_a_flat_floor():
    # issue 15: from one demonstration, the reward must still order states by how close they are
    # to the expert's and keep a slope far from them (no flat floor over random states)
    made, demos = _one_demo_made()
    env = make_env(POINT_REACH_ID, seed=3)
    rand = random_policy_transitions(env, episodes=10, max_steps=50, seed=3)
    shape = DensityRewardShape.from_demonstrations(made, demos, random_transitions=rand)
    reward = DensityReward(made, shape=shape)
    held_out = expert_demonstrations(POINT_REACH_ID, num_trajectories=5, seed=1)
    g = torch.Generator().manual_seed(0)
    obs, act = held_out["observation"], held_out["action"]
    std = torch.cat([demos["observation"], demos["action"]], -1).std(0)
    noise = torch.randn(obs.shape[0], 4, generator=g) * 0.5 * std
    perturbed = (obs + noise[:, :2], (act + noise[:, 2:]).clamp(-1, 1))
    r_e = reward.reward(obs, act).squeeze(-1)
    r_p = reward.reward(*perturbed).squeeze(-1)
    r_r = reward.reward(rand["observation"], rand["action"]).squeeze(-1)
    medians = (r_e.median().item(), r_p.median().item(), r_r.median().item())  # measured: -0.56, -0.92, -2.55
    assert medians[0] > medians[1] + 0.2 and medians[1] > medians[2] + 1.0, medians
    assert (r_e[:, None] > r_p[None, :]).float().mean() > 0.6  # AUC expert vs perturbed
    assert (r_e[:, None] > r_r[None, :]).float().mean() > 0.9  # AUC expert vs random
    assert (r_p[:, None] > r_r[None, :]).float().mean() > 0.7  # AUC perturbed vs random
    assert (r_r <= shape.floor + 1e-3).float().mean() < 0.01  # no flat floor
    assert r_r.unique().numel() > 0.9 * r_r.numel()  # random states stay distinguished (a slope)
    assert shape.floor <= r_r.min() and r_e.max() <= 0.0  # bounded: (floor, 0]
    # a fall is worth less than 95 % of the random policy's steps, and less than the perturbed expert's
    assert (r_r > shape.absorbing).float().mean() >= 0.94 and shape.absorbing < medians[1]
    # the same pairs through the raw log q with the literal floor: most random pairs sit on it
    literal = DensityReward(made, clip_min=density_reward_floor(made, demos, margin=20.0, quantile=0.0))
    flat = literal.reward(rand["observation"], rand["action"]).squeeze(-1)
    assert (flat == flat.min()).float().mean() > (r_r == r_r.min()).float().mean()


class _SharpGaussian(DensityModel):
    """An isotropic Gaussian of std ``sigma`` in standardised units: a known, sharp density."""

    def __init__(self, observation_dim: int, action_dim: int, sigma: float) -> None:
        super().__init__(observation_dim, action_dim)
        self.log_sigma = math.log(sigma)

    def log_prob_standardized(self, z: torch.Tensor) -> torch.Tensor:
        return gaussian_log_prob(z, torch.zeros(()), torch.tensor(self.log_sigma)).sum(-1)


def _near_deterministic_expert(n: int = 1000, settled: float = 0.9, seed: int = 0):
    """An expert that settles at a fixed point (as a balancing task's does): most pairs identical."""
    g = torch.Generator().manual_seed(seed)
    x = 0.3 * torch.randn(n, 4, generator=g)
    x[: int(settled * n)] = 0.0
    return TensorDict({"observation": x[:, :3], "action": x[:, 3:]}, [n])


def test_a_near_deterministic_expert_keeps_random_states_off_the_floor_and_a_fall_below_them():
    # measured on InvertedDoublePendulum-v5 (issue 15): 9 in 10 expert pairs at the upright fixed
    # point made the interquartile spread of log q 0.006 nats, and 78 % of a random policy's pairs
    # sat on the floor, below the perturbed absorbing reward: SAC learned to fall
    demos = _near_deterministic_expert()
    density = _SharpGaussian(3, 1, sigma=0.05)
    density.fit_standardization(demos["observation"], demos["action"])
    g = torch.Generator().manual_seed(1)
    rand = TensorDict({"observation": torch.rand(500, 3, generator=g) * 2 - 1,
                       "action": torch.rand(500, 1, generator=g) * 2 - 1}, [500])
    old = DensityRewardShape.from_demonstrations(density, demos, spread_noise=None, absorbing="perturbed")
    new = DensityRewardShape.from_demonstrations(density, demos, random_transitions=rand)
    with density.scoring():
        log_q = density.log_prob(rand["observation"], rand["action"])
    assert old.spread == pytest.approx(1e-3)  # the interquartile spread of 900 equal values is 0
    assert (old(log_q) <= old.floor + 1e-3).float().mean() > 0.5  # flat floor
    assert (old(log_q) > old.absorbing).float().mean() < 0.5  # falling beats most random states
    r = new(log_q)
    assert new.spread > 1.0 and (r <= new.floor + 1e-3).float().mean() < 0.01  # sloped, off the floor
    assert r.unique().numel() > 0.9 * r.numel()
    assert 0.94 <= (r > new.absorbing).float().mean() <= 0.96  # a fall below 95 % of random steps
    with density.scoring():
        expert_r = new(density.log_prob(demos["observation"], demos["action"]))
    assert expert_r.median() > r.quantile(0.95)  # still ranked far above random


def test_absorbing_modes_and_their_errors():
    demos = _near_deterministic_expert()
    density = _SharpGaussian(3, 1, sigma=0.05)
    density.fit_standardization(demos["observation"], demos["action"])
    rand = TensorDict({"observation": torch.rand(200, 3) * 2 - 1, "action": torch.rand(200, 1) * 2 - 1}, [200])
    shapes = {m: DensityRewardShape.from_demonstrations(density, demos, absorbing=m, random_transitions=rand)
              for m in ABSORBING_MODES}
    assert shapes["off_support"].absorbing == min(shapes["perturbed"].absorbing, shapes["random"].absorbing)
    assert shapes["floor"].absorbing == shapes["floor"].floor and shapes["floor"].absorbing_is_floor
    assert all(s.absorbing >= s.floor for s in shapes.values())
    with pytest.raises(ValueError, match="random_policy_transitions"):
        DensityRewardShape.from_demonstrations(density, demos)  # off_support needs the random pairs
    with pytest.raises(ValueError, match="absorbing must be one of"):
        DensityRewardShape.from_demonstrations(density, demos, absorbing="zero", random_transitions=rand)
    with pytest.raises(ValueError, match="absorbing_quantile"):
        DensityRewardShape.from_demonstrations(density, demos, absorbing_quantile=0.9, random_transitions=rand)


def test_standardized_log_shape_is_the_literal_log_q_in_spread_units_and_ranks_policies_as_it_does():
    demos = _near_deterministic_expert()
    density = _SharpGaussian(3, 1, sigma=0.05)
    density.fit_standardization(demos["observation"], demos["action"])
    rand = TensorDict({"observation": torch.rand(200, 3) * 2 - 1, "action": torch.rand(200, 1) * 2 - 1}, [200])
    log, std = (DensityRewardShape.from_demonstrations(density, demos, kind=k, random_transitions=rand, seed=3)
                for k in ("log", "log_standardized"))
    robust = DensityRewardShape.from_demonstrations(density, demos, random_transitions=rand, seed=3)
    assert std.spread == robust.spread > 0  # the robust shape's unit, the perturbation bound included
    assert std.log_q_floor == pytest.approx(log.log_q_floor, abs=1e-3)  # the same floor in log q
    x = torch.cat([torch.linspace(log.log_q_floor - 50.0, std.center + 5.0, 1001), torch.tensor([-1e6])])
    torch.testing.assert_close(std(x), (log(x) - std.center) / std.spread, rtol=1e-5, atol=1e-4)
    assert std(torch.tensor([-1e6])).item() == std.floor  # clipped, like the literal reward
    # both absorbing rewards (perturbed median, random quantile) commute with the affine map
    assert std.absorbing == pytest.approx((log.absorbing - std.center) / std.spread, rel=1e-4, abs=1e-4)
    # discounted values with the absorbing tail: an affine map of the literal ones, so the same order
    g = torch.Generator().manual_seed(0)
    episodes = [(std.center + 30.0 * torch.randn(int(n), generator=g), bool(fell))
                for n, fell in ((1000, False), (120, True), (400, True), (1000, False), (30, True))]

    def value(shape, lq, fell):
        r = shape(lq).double()
        v = float((0.99 ** torch.arange(r.numel(), dtype=torch.float64) * r).sum())
        return v + (0.99 ** r.numel() * shape.absorbing / 0.01 if fell else 0.0)

    v_log = [value(log, lq, fell) for lq, fell in episodes]
    v_std = [value(std, lq, fell) for lq, fell in episodes]
    assert sorted(range(5), key=v_log.__getitem__) == sorted(range(5), key=v_std.__getitem__)
    for a, b in zip(v_log, v_std):
        assert b == pytest.approx((a - std.center / 0.01) / std.spread, rel=1e-4, abs=1e-2)


def test_soft_floor_shape_is_the_standardized_log_above_its_knee_and_keeps_a_slope_below():
    demos = _near_deterministic_expert()
    density = _SharpGaussian(3, 1, sigma=0.05)
    density.fit_standardization(demos["observation"], demos["action"])
    std, soft = (DensityRewardShape.from_demonstrations(density, demos, kind=k, absorbing="perturbed", seed=3)
                 for k in ("log_standardized", "log_soft_floor"))
    assert soft.knee == std.floor and soft.spread == std.spread and soft.center == std.center
    above = torch.linspace(std.log_q_floor, std.center + 5.0, 501)
    torch.testing.assert_close(soft(above), std(above), rtol=0, atol=1e-5)  # the same reward above the knee
    below = torch.linspace(std.log_q_floor - 1e4 * std.spread, std.log_q_floor, 2001)
    r = soft(below)
    assert bool((r[1:] > r[:-1]).all())  # strictly increasing: no flat floor, where std is flat
    assert bool((std(below) == std.floor).all())
    # r = f - log(1 + f - z) below the knee f, bounded far below it
    z = (below - soft.center) / soft.spread
    torch.testing.assert_close(r, soft.knee - torch.log1p(soft.knee - z), rtol=0, atol=1e-3)
    assert soft(torch.tensor([-1e30])).item() == soft.floor == pytest.approx(soft.knee - math.log1p(1e6))
    # its slope is continuous at the knee: one spread below it costs about one unit
    eps = 1e-2 * soft.spread
    knee_lq = soft.center + soft.knee * soft.spread
    at = torch.tensor([knee_lq - eps, knee_lq, knee_lq + eps], dtype=torch.float64)
    d = soft(at).diff() / 1e-2  # per spread of log q
    torch.testing.assert_close(d, torch.ones(2, dtype=torch.float64), rtol=0, atol=2e-2)
    # the perturbed absorbing reward is the perturbed median's reward, off the flat floor
    assert soft.floor < soft.absorbing <= std.absorbing + 1e-6
    with pytest.raises(ValueError, match="knee"):
        DensityRewardShape(soft.kind, soft.center, soft.spread, soft.floor)  # the soft floor needs its knee
    with pytest.raises(ValueError, match="knee"):
        DensityRewardShape(std.kind, std.center, std.spread, std.floor, knee=-3.0)


@pytest.mark.parametrize("kind", ["log", "log_standardized", "log_soft_floor"])
def test_ceiling_caps_the_linear_shapes_at_an_expert_quantile_and_changes_nothing_below_it(kind):
    # a density peak off the expert's support (an energy model's unnormalised log q far above every expert
    # pair) must pay no more than the expert's own high pairs; below the cap the shape is unchanged
    g = torch.Generator().manual_seed(0)
    log_q = 3.0 * torch.randn(2000, generator=g, dtype=torch.float64)
    free = DensityRewardShape.from_log_probs(log_q, kind=kind)
    capped = DensityRewardShape.from_log_probs(log_q, kind=kind, ceiling_quantile=0.99)
    assert free.ceiling is None and (capped.floor, capped.center, capped.spread) == (free.floor, free.center, free.spread)
    q99 = float(log_q.quantile(0.99))
    assert capped.ceiling == pytest.approx(float(free(torch.tensor([q99], dtype=torch.float64))), rel=1e-5)
    below = torch.linspace(free.log_q_floor - 100.0, q99 - 1e-3, 1001, dtype=torch.float64)
    torch.testing.assert_close(capped(below), free(below), rtol=0, atol=1e-6)
    peaks = torch.tensor([q99 + 1.0, q99 + 50 * free.spread, 1e30], dtype=torch.float64)
    assert bool((capped(peaks) == capped.ceiling).all()) and bool((free(peaks) > capped.ceiling).all())
    r = capped(torch.linspace(-1e3, 1e3, 4001, dtype=torch.float64))
    assert bool((r[1:] >= r[:-1]).all())  # still monotone in log q
    assert capped.absorbing <= capped.ceiling
    top = DensityRewardShape.from_log_probs(log_q, kind=kind, ceiling_quantile=1.0)  # the expert's highest pair
    assert float(top(log_q).max()) == pytest.approx(top.ceiling, rel=1e-5)


def test_ceiling_is_refused_where_it_has_no_meaning():
    log_q = torch.linspace(-2.0, 2.0, 101)
    with pytest.raises(ValueError, match="bounded above at 0 already"):
        DensityRewardShape.from_log_probs(log_q, kind="robust", ceiling_quantile=0.99)
    with pytest.raises(ValueError, match=r"ceiling_quantile must be in \[0.5, 1\]"):
        DensityRewardShape.from_log_probs(log_q, kind="log_soft_floor", ceiling_quantile=0.2)
    shape = DensityRewardShape.from_log_probs(log_q, kind="log_soft_floor")
    with pytest.raises(ValueError, match="above the floor"):
        DensityRewardShape(shape.kind, shape.center, shape.spread, shape.floor, knee=shape.knee, ceiling=shape.knee)


def test_loaded_density_scores_repeatably(tmp_path):
    # spectral normalisation steps its power iteration on every training-mode forward, so a
    # density loaded in training mode scored the same pairs differently each time (0.65 nats on Hopper)
    made, demos = _one_demo_made()
    made.train()
    o, a = demos["observation"], demos["action"]
    with made.scoring():
        first = made.log_prob(o, a)
    assert made.training
    with made.scoring():
        torch.testing.assert_close(made.log_prob(o, a), first, rtol=0, atol=0)
    made.log_prob(o, a)  # a training-mode forward moves the power iteration ...
    with made.scoring():
        assert not torch.equal(made.log_prob(o, a), first)  # ... and with it the scores
    back = load_density(save_density(made, tmp_path / "density.pt"))
    assert not back.training  # loaded for scoring
    with back.scoring():
        again = back.log_prob(o, a)
    torch.testing.assert_close(back.log_prob(o, a), again, rtol=0, atol=0)


def test_reward_shape_is_monotone_bounded_and_its_floor_ignores_one_outlier():
    log_q = torch.cat([torch.randn(999) * 3 + 20.0, torch.tensor([-504.0])])  # one first-step outlier
    robust = DensityRewardShape.from_log_probs(log_q)
    x = torch.linspace(-1e7, 40.0, 10001)
    r = robust(x)
    assert bool((r[1:] >= r[:-1]).all()) and bool((r <= 0).all()) and r.min() >= robust.floor
    assert robust(torch.tensor([20.0])).item() == pytest.approx(-0.527, abs=0.01)  # the median's reward
    literal = DensityRewardShape.from_log_probs(log_q, kind="log", floor_quantile=0.01, floor_margin=20.0)
    assert -40.0 < literal.floor < -5.0  # 1 % quantile (~13) minus 20, not -524
    assert literal(torch.tensor([-1e4])).item() == literal.floor
    scaled = DensityRewardShape.from_log_probs(log_q, scale="spread")  # about nats near the median
    torch.testing.assert_close(scaled(x), robust.spread * robust(x))
    assert scaled.floor == pytest.approx(robust.spread * robust.floor, rel=1e-6)
    with pytest.raises(ValueError, match="scale must be"):
        DensityRewardShape.from_log_probs(log_q, scale=-1.0)
    with pytest.raises(ValueError, match="kind must be one of"):
        DensityRewardShape.from_log_probs(log_q, kind="tanh")
    with pytest.raises(ValueError, match="not both"):
        DensityReward(MADE(2, 1, hidden_sizes=(8,)), shape=robust, clip_min=-1.0)


def test_cached_reward_rows_written_before_the_transform_are_scored():
    # issue 15, bug: rows that entered the buffer without the cache read back as a cached 0.0
    made = MADE(3, 2, hidden_sizes=(8, 8))
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(200), batch_size=100)
    first, second = make_batch(50), make_batch(50)
    rb.extend(first)
    transform = DensityReward(made, cache_key=("next", "density_reward"))
    rb.append_transform(transform)
    rb.extend(second)
    sample = rb.sample()
    expected = made.log_prob(sample["observation"], sample["action"]).unsqueeze(-1)
    torch.testing.assert_close(sample["next", "reward"], expected, rtol=1e-5, atol=1e-5)
    assert (sample["index"] < 50).any() and (sample["index"] >= 50).any()
    # and a stored term without its flag (an older checkpoint's rows) is recomputed, not trusted
    stale = make_batch(8)
    stale["next", "density_reward"] = torch.zeros(8, 1)
    out = DensityReward(made, cache_key=("next", "density_reward"))(stale)
    torch.testing.assert_close(out["next", "reward"], made.log_prob(stale["observation"], stale["action"]).unsqueeze(-1))
