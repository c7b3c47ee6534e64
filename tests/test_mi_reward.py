import math

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs.utils import check_env_specs

from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.objectives import NWJCriticLoss
from torchrl_ndi.transforms import GaussianKernelCritic, LearnedCritic, MIReward, mi_reward_terms

from conftest import make_batch


def _one_d_batch(s, s_next):
    s = torch.tensor(s).unsqueeze(-1)
    s_next = torch.tensor(s_next).unsqueeze(-1)
    n = s.shape[0]
    return TensorDict(
        observation=s, next=TensorDict(observation=s_next, reward=torch.zeros(n, 1), batch_size=[n]), batch_size=[n]
    )


def test_mi_reward_matches_hand_computation():
    s, s_next, gamma, lam = [0.0, 1.0, 3.0], [0.5, 1.0, 2.0], 0.9, 0.3

    def f(x, y):  # GaussianKernelCritic(1, bandwidth=1, offset=1) on unstandardised states
        return 1.0 - (y - x) ** 2 / 2.0

    expected = []
    for i in range(3):
        others = [j for j in range(3) if j != i]
        over_states = sum(math.exp(f(s[j], s_next[i])) for j in others) / 2
        over_next = sum(math.exp(f(s[i], s_next[j])) for j in others) / 2
        expected.append(lam * (gamma * f(s[i], s_next[i]) - gamma / math.e * (over_states + over_next)))

    out = MIReward(GaussianKernelCritic(1), lambda_f=lam, gamma=gamma, marginals="batch",
                   standardization="critic")(_one_d_batch(s, s_next))
    torch.testing.assert_close(out["next", "reward"].squeeze(-1), torch.tensor(expected), rtol=1e-5, atol=1e-6)


def test_lambda_zero_gives_exactly_zero():
    batch = make_batch(32)
    batch["next", "reward"] = torch.randn(32, 1)
    before = batch["next", "reward"].clone()
    out = MIReward(GaussianKernelCritic(3), lambda_f=0.0)(batch)
    assert torch.equal(out["next", "reward"], before)
    replaced = MIReward(GaussianKernelCritic(3), lambda_f=0.0, mode="replace")(make_batch(8))
    assert torch.equal(replaced["next", "reward"], torch.zeros(8, 1))


def test_fixed_critic_standardises_states():
    critic = GaussianKernelCritic(2, bandwidth=0.5)
    states = torch.randn(100, 2) * torch.tensor([10.0, 0.1]) + 3.0
    critic.fit_standardization(states)
    a, b = states[:4], states[4:8]
    z_a, z_b = (a - critic.loc) / critic.scale, (b - critic.loc) / critic.scale
    expected = 1.0 - ((z_b - z_a) ** 2).sum(-1) / (2 * 0.25 * 2)
    torch.testing.assert_close(critic(a, b), expected)


def test_mi_reward_pays_for_spreading_out():
    # same transitions (identical step s -> s + 0.1), but one batch crowded in one spot and
    # one spread out: the marginal term must charge the crowded one
    critic = GaussianKernelCritic(2)
    crowded = torch.randn(64, 2) * 0.05
    spread = torch.randn(64, 2) * 3.0
    r_crowded = mi_reward_terms(critic, crowded, crowded + 0.1, gamma=0.99)
    r_spread = mi_reward_terms(critic, spread, spread + 0.1, gamma=0.99)
    assert r_spread.mean() > r_crowded.mean() + 0.5


def test_mi_reward_on_replay_buffer_and_env():
    rb = TensorDictReplayBuffer(
        storage=LazyTensorStorage(64), batch_size=16,
        transform=MIReward(GaussianKernelCritic(3), lambda_f=1.0, marginals="batch", standardization="critic"),
    )
    rb.extend(make_batch(64))
    sample = rb.sample()
    again = mi_reward_terms(GaussianKernelCritic(3), sample["observation"], sample["next", "observation"], gamma=0.99)
    torch.testing.assert_close(sample["next", "reward"].squeeze(-1), again)

    t = MIReward(GaussianKernelCritic(2), lambda_f=0.5, out_key="mi_reward", mode="replace", memory_size=8)
    env = make_env(POINT_REACH_ID).append_transform(t)
    check_env_specs(env)
    td = env.rollout(20)
    assert torch.isfinite(td["next", "mi_reward"]).all()
    assert t._memory_states.shape == (8, 2)  # bounded FIFO memory


def test_mi_reward_bad_input():
    with pytest.raises(ValueError, match="lambda_f"):
        MIReward(GaussianKernelCritic(2), lambda_f=-1)
    with pytest.raises(TypeError, match="MICritic"):
        MIReward(torch.nn.Linear(2, 1))
    with pytest.raises(ValueError, match="at least 2 transitions"):
        MIReward(GaussianKernelCritic(3), lambda_f=1.0)(make_batch(1))
    with pytest.raises(ValueError, match="states of size 2"):
        MIReward(GaussianKernelCritic(2), lambda_f=1.0)(make_batch(4, obs_dim=3))
    with pytest.raises(KeyError, match="MIReward reads"):
        MIReward(GaussianKernelCritic(3))(make_batch(4).exclude("observation"))
    with pytest.raises(ValueError, match="bandwidth"):
        GaussianKernelCritic(2, bandwidth=0)


def test_learned_critic_learns_dependence_with_nwj():
    torch.manual_seed(0)
    critic = LearnedCritic(2, hidden_sizes=(64,), embedding_dim=16)
    loss = NWJCriticLoss(critic)
    opt = torch.optim.Adam(critic.parameters(), lr=3e-3)

    def batch(n=256):
        s = torch.randn(n, 2)
        return TensorDict(observation=s, next=TensorDict(observation=s + 0.3 * torch.randn(n, 2), batch_size=[n]),
                          batch_size=[n])

    start = loss(batch())["mi_estimate"].item()
    for _ in range(400):
        out = loss(batch())
        opt.zero_grad()
        out["loss_critic"].backward()
        opt.step()
    estimates = [loss(batch(1024))["mi_estimate"].item() for _ in range(5)]
    # true I(s; s') for s' = s + 0.3 eps in 2-D: 2 * 0.5 * log(1 + 1 / 0.09) = 2.49 nats
    assert start < 0.5
    assert 1.2 < sum(estimates) / 5 < 2.49 + 0.1  # a lower bound that has learned most of it


def test_recent_marginals_come_from_the_last_written_transitions():
    # issue 15: the marginals are the current policy's, i.e. the newest transitions, not the
    # whole buffer; states are measured in the marginals' own spread
    critic = GaussianKernelCritic(3)
    t = MIReward(critic, lambda_f=1.0, memory_size=32)
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(200), batch_size=16, transform=t)
    old, new = make_batch(100), make_batch(50)
    new["observation"] += 5.0
    new["next", "observation"] += 5.0
    rb.extend(old)
    rb.extend(new)
    recent_s, recent_n = new["observation"][-32:], new["next", "observation"][-32:]
    torch.testing.assert_close(t._memory_states, recent_s)
    sample = rb.sample()
    pool = torch.cat([recent_s, recent_n])
    expected = mi_reward_terms(critic, sample["observation"], sample["next", "observation"], gamma=0.99,
                               marginal_states=recent_s, marginal_next_states=recent_n,
                               standardization=(pool.mean(0), pool.std(0)))
    torch.testing.assert_close(sample["next", "reward"].squeeze(-1), expected)


def test_mi_term_stays_small_off_a_narrow_experts_support():
    # issue 15: a critic standardised by a narrow expert (std 0.003 in a coordinate) made
    # lambda_f * r_f reach tens on other states; in the marginals' own units it stays of order lambda_f
    torch.manual_seed(0)
    expert = torch.randn(1000, 3) * torch.tensor([1.0, 0.003, 0.5])
    critic = GaussianKernelCritic(3)
    critic.fit_standardization(expert)
    steps = torch.randn(256, 3).cumsum(0) * 0.1  # a random walk far from the expert's support
    states, next_states = steps[:-1], steps[1:]
    untruncated = GaussianKernelCritic(3, max_distance=math.inf)
    untruncated.fit_standardization(expert)
    r_expert_units = 0.005 * mi_reward_terms(untruncated, states, next_states, gamma=0.99)
    t = MIReward(critic, lambda_f=0.005)
    r = t.term(TensorDict(observation=states, batch_size=[255]),
               TensorDict(observation=next_states, batch_size=[255])).squeeze(-1)
    assert r_expert_units.min() < -1.0  # the defect this guards against
    assert r.abs().max() < 0.02 and r.max() <= 0.005 * 0.99  # r_f <= gamma with the fixed critic


def test_marginal_units_make_the_mi_term_blind_to_the_occupancys_scale():
    """What the default standardisation trades away (documented in design.rst): measured in the
    marginals' own units, ``r_f`` of a collapsed occupancy equals that of a spread one, so the MI
    term cannot penalise a policy whose states shrink to a point (standing still); in fixed
    units (the critic's) the collapsed one scores lower."""
    from tensordict import TensorDict

    from torchrl_ndi.transforms import GaussianKernelCritic, MIReward

    def batch(scale, n=256, d=11):
        g = torch.Generator().manual_seed(0)
        s = torch.randn(n, d, generator=g) * scale
        nxt = s + 0.1 * scale * torch.randn(n, d, generator=g)
        return TensorDict(observation=s, next=TensorDict(observation=nxt, reward=torch.zeros(n, 1), batch_size=[n]),
                          batch_size=[n])

    def mean_rf(standardization, scale):
        t = MIReward(GaussianKernelCritic(11), lambda_f=1.0, standardization=standardization)
        b = batch(scale)
        t.inv(b.clone())  # the batch is the recent-transition memory too
        return float(t(b.clone())["next", "reward"].mean())

    own = [mean_rf("marginals", s) for s in (1e-3, 1.0, 10.0)]
    assert max(own) - min(own) < 0.05
    assert mean_rf("critic", 1e-3) < mean_rf("critic", 1.0) - 0.5


def test_a_jump_where_the_recent_states_do_not_vary_keeps_the_mi_term_bounded():
    # issue 15, InvertedDoublePendulum-v5 (batch means of the SAC reward reached -1e8): a coordinate
    # constant over the recent-policy memory puts any older transition that moved in it arbitrarily
    # many marginal units away
    g = torch.Generator().manual_seed(0)
    memory = torch.randn(1000, 4, generator=g) * torch.tensor([1.0, 1.0, 1.0, 0.0])  # last one constant
    s = torch.randn(64, 4, generator=g) * torch.tensor([1.0, 1.0, 1.0, 0.0])
    nxt = s + 0.1 * torch.randn(64, 4, generator=g) * torch.tensor([1.0, 1.0, 1.0, 0.0])
    nxt[0, 3] = 2.0  # a jump in the constant coordinate
    batch = TensorDict(observation=s, next=TensorDict(observation=nxt, reward=torch.zeros(64, 1), batch_size=[64]),
                       batch_size=[64])
    memory_td = TensorDict(observation=memory[:-1], next=TensorDict(observation=memory[1:], batch_size=[999]),
                           batch_size=[999])

    def r(critic):
        t = MIReward(critic, lambda_f=0.005, gamma=0.99)
        t.inv(memory_td)
        return t(batch.clone())["next", "reward"].squeeze(-1)

    assert r(GaussianKernelCritic(4, max_distance=math.inf))[0] < -1e6  # the defect
    bounded = r(GaussianKernelCritic(4))
    bound = 0.005 * 0.99 * (1.0 - 12.5 - 2.0)  # lambda_f (gamma (offset - 5^2 / 2) - 2 gamma)
    assert bounded.min() >= bound - 1e-6 and bounded[0] < bounded[1:].min()  # bounded, still the worst
    with pytest.raises(ValueError, match="max_distance"):
        GaussianKernelCritic(4, max_distance=0.0)


@pytest.mark.parametrize("dim,rho", [(2, 0.95), (4, 0.9)])
def test_adaptive_kernel_critic_nears_the_true_mutual_information(dim, rho):
    # s ~ N(0, I), s' = rho s + sqrt(1 - rho^2) eps: I(s; s') = -dim/2 log(1 - rho^2) exactly. The
    # adapted kernel's NWJ bound must stay below it (a lower bound), come within 25 % of it, and beat
    # the default fixed kernel (bandwidth 1, offset 1) by far; its value is the bound computed directly
    import math

    from torchrl_ndi.transforms import AdaptiveKernelCritic

    g = torch.Generator().manual_seed(0)
    s = torch.randn(1000, dim, generator=g)
    n = rho * s + math.sqrt(1 - rho**2) * torch.randn(1000, dim, generator=g)
    true = -dim / 2 * math.log(1 - rho**2)

    def nwj(critic):
        f = critic.pairwise_standardized(s, n)
        off = ~torch.eye(1000, dtype=torch.bool)
        return float(f.diagonal().mean() - f[off].exp().mean() / math.e)

    critic = AdaptiveKernelCritic(dim)
    bound = critic.adapt(s, n)
    assert bound == pytest.approx(nwj(critic), abs=1e-4)
    assert 0.75 * true < bound < true
    assert nwj(GaussianKernelCritic(dim)) < 0.3 * true
    # independent states: no information, and the bound says so
    assert critic.adapt(s, torch.randn(1000, dim, generator=g)) < 0.05


def test_mi_reward_adapts_its_critic_to_the_written_transitions_only():
    from torchrl_ndi.transforms import AdaptiveKernelCritic

    g = torch.Generator().manual_seed(1)
    s = torch.randn(400, 3, generator=g)
    batch = TensorDict(observation=s, next=TensorDict(observation=s + 0.05 * torch.randn(400, 3, generator=g),
                                                        reward=torch.zeros(400, 1), batch_size=[400]), batch_size=[400])
    t = MIReward(AdaptiveKernelCritic(3), lambda_f=1.0)
    assert (t.critic.bandwidth, t.critic.offset, t.critic.bound) == (1.0, 1.0, None)
    t.on_write(batch)  # predictable transitions: a narrow kernel and a large offset
    fitted = (t.critic.bandwidth, t.critic.offset)
    assert fitted[0] < 0.5 and fitted[1] > 3.0 and t.critic.bound > 2.0
    # scoring other transitions outside the pipeline leaves the fitted critic as it was
    t.reward(torch.randn(50, 3, generator=g), torch.randn(50, 3, generator=g))
    assert (t.critic.bandwidth, t.critic.offset) == fitted
    with pytest.raises(ValueError, match="M >= 2"):
        t.critic.adapt(s[:1], s[:1])


@pytest.mark.parametrize("process", ["gaussian", "walk"])
def test_a_batch_scored_as_its_own_marginals_fits_the_adaptive_critic_on_at_most_marginal_samples(process):
    # an evaluation scores 5 episodes of 1000 steps together, as their own marginals: fitting the
    # critic on all 5000 transitions cost 30 times the fixed kernel's scoring (15 bandwidths x 5000^2,
    # benchmarks/adaptive_critic_eval_cost.py). At most marginal_samples, drawn uniformly, must pay the
    # batch nearly what the whole batch's fit does, also on a random walk, where an evenly spaced subset
    # (no pairs of states close in time) paid -116 a step against 5.5 on that benchmark's 11-D walk; and
    # consume no global random numbers
    import math

    from torchrl_ndi.transforms import AdaptiveKernelCritic

    g = torch.Generator().manual_seed(2)
    if process == "gaussian":
        s = torch.randn(3000, 2, generator=g)
        n = 0.95 * s + math.sqrt(1 - 0.95**2) * torch.randn(3000, 2, generator=g)
    else:
        walk = torch.cumsum(0.1 * torch.randn(3001, 2, generator=g), 0)
        s, n = walk[:-1], walk[1:]
    fitted_on = []

    class Recording(AdaptiveKernelCritic):
        def adapt(self, states, next_states):
            fitted_on.append(states.shape[0])
            return super().adapt(states, next_states)

    t = MIReward(Recording(2), lambda_f=1.0, marginal_samples=256)
    rng = torch.get_rng_state()
    with t.own_marginals():
        r = t(_transitions(s, n))["next", "reward"]
        bound = t.critic.bound
    assert fitted_on == [256] and r.shape == (3000, 1) and torch.isfinite(r).all()
    assert torch.equal(torch.get_rng_state(), rng)
    whole = MIReward(AdaptiveKernelCritic(2), lambda_f=1.0, marginal_samples=3000)  # fitted on all 3000
    with whole.own_marginals():
        r_whole = whole(_transitions(s, n))["next", "reward"]
        assert bound == pytest.approx(whole.critic.bound, rel=0.1)
    assert float(r.mean()) == pytest.approx(float(r_whole.mean()), rel=0.1)
    # repeatable: the same batch scored again pays the same
    with t.own_marginals():
        t._fit_generator = None
        assert torch.equal(t(_transitions(s, n))["next", "reward"], r)
    # a batch within marginal_samples is fitted whole
    fitted_on.clear()
    t.reward(s[:100], n[:100])
    assert fitted_on == [100]


def _transitions(states: torch.Tensor, next_states: torch.Tensor) -> TensorDict:
    n = states.shape[0]
    return TensorDict(observation=states, next=TensorDict(observation=next_states, reward=torch.zeros(n, 1),
                                                          batch_size=[n]), batch_size=[n])


@pytest.mark.parametrize("adaptive", [False, True])
def test_own_marginals_charge_a_frozen_policy_the_least_whatever_the_training_memory(adaptive):
    from torchrl_ndi.transforms import AdaptiveKernelCritic

    g = torch.Generator().manual_seed(0)
    critic = AdaptiveKernelCritic(3) if adaptive else GaussianKernelCritic(3)
    t = MIReward(critic, lambda_f=1.0, gamma=0.99)
    walk = torch.cumsum(0.3 * torch.randn(400, 3, generator=g), 0)  # the training policy: spread, predictable
    t.on_write(_transitions(walk[:-1], walk[1:]))
    memory = t._memory_states.clone()
    fitted = (critic.bandwidth, critic.offset)
    frozen = _transitions(torch.ones(100, 3), torch.ones(100, 3))
    against_memory = t(frozen.clone())["next", "reward"]
    with t.own_marginals():
        own = t(frozen.clone())["next", "reward"]
    # against the spread memory, staying put is the most predictable transition there is and the
    # memory is not crowded around it; by its own occupancy it is the most crowded: -gamma per step
    assert float(own.mean()) == pytest.approx(-0.99, abs=1e-4)
    assert float(against_memory.mean()) > float(own.mean()) + 1.0
    assert t.marginals.value == "recent" and torch.equal(t._memory_states, memory)
    assert (critic.bandwidth, critic.offset) == fitted


def test_evaluation_scores_the_mi_term_by_the_evaluated_episodes_own_occupancy():
    from torchrl.envs import EnvBase

    from torchrl_ndi.training import evaluate_policy

    class Frozen(EnvBase):  # the observation never changes, whatever the action
        def __init__(self):
            super().__init__(batch_size=[])
            from torchrl.data import Bounded, Composite, Unbounded
            self.observation_spec = Composite(observation=Unbounded(shape=(3,)))
            self.action_spec = Bounded(-1.0, 1.0, shape=(1,))
            self.reward_spec = Unbounded(shape=(1,))

        def _reset(self, td):
            return TensorDict(observation=torch.ones(3), done=torch.zeros(1, dtype=torch.bool),
                              terminated=torch.zeros(1, dtype=torch.bool))

        def _step(self, td):
            return TensorDict(observation=torch.ones(3), reward=torch.zeros(1), done=torch.zeros(1, dtype=torch.bool),
                              terminated=torch.zeros(1, dtype=torch.bool))

        def _set_seed(self, seed):
            pass

    g = torch.Generator().manual_seed(1)
    t = MIReward(GaussianKernelCritic(3), lambda_f=1.0, gamma=0.99)
    walk = torch.cumsum(0.3 * torch.randn(400, 3, generator=g), 0)
    t.on_write(_transitions(walk[:-1], walk[1:]))
    result = evaluate_policy(Frozen(), None, num_episodes=2, max_steps=20, imitation_reward=t)
    assert result.imitation_returns.tolist() == pytest.approx([-0.99 * 20, -0.99 * 20], abs=1e-3)
