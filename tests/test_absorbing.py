import pytest
import torch

from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.transforms import AbsorbingStateReward

from conftest import make_batch


def test_terminated_transitions_get_the_absorbing_tail_and_stay_terminated():
    gamma, r_abs = 0.9, -5.0
    term = torch.tensor([False, True, False, True])
    batch = make_batch(4, terminated=term)
    batch["next", "truncated"][2] = True  # a time limit: must be left alone
    batch["next", "reward"] = torch.tensor([[1.0], [1.0], [1.0], [-100.0]])
    out = AbsorbingStateReward(r_abs, gamma=gamma, relative=False)(batch.clone())
    tail = gamma * r_abs / (1 - gamma)
    expected = torch.tensor([[1.0], [1.0 + tail], [1.0], [r_abs + tail]])  # -100 floored at r_abs
    torch.testing.assert_close(out["next", "reward"], expected)
    # not hidden: the flags are untouched, so SAC does not bootstrap through the fall
    assert torch.equal(out["next", "terminated"].squeeze(-1), term)
    assert out["next", "truncated"][2]
    # relative form: every reward measured from the absorbing one, no tail
    rel = AbsorbingStateReward(r_abs, gamma=gamma)(batch.clone())
    torch.testing.assert_close(rel["next", "reward"], torch.tensor([[6.0], [6.0], [6.0], [0.0]]))
    assert torch.equal(rel["next", "terminated"].squeeze(-1), term)


def test_relative_form_shifts_every_discounted_return_by_one_constant():
    # so the optimal policy and every advantage are the same in both forms (issue 15: only the
    # critic's conditioning changes)
    gamma, r_abs = 0.99, -12.9
    g = torch.Generator().manual_seed(0)
    absolute = AbsorbingStateReward(r_abs, gamma=gamma, floor=False, relative=False)
    relative = AbsorbingStateReward(r_abs, gamma=gamma, floor=False)
    for k in (1, 2, 7, 40):
        fall = make_batch(k, obs_dim=1, act_dim=1, terminated=torch.arange(k) == k - 1)
        fall["next", "reward"] = torch.randn(k, 1, generator=g) * 5
        disc = gamma ** torch.arange(k, dtype=torch.float64)
        v_abs = (disc * absolute(fall.clone())["next", "reward"].squeeze(-1).double()).sum()
        v_rel = (disc * relative(fall.clone())["next", "reward"].squeeze(-1).double()).sum()
        assert float(v_abs - v_rel) == pytest.approx(r_abs / (1 - gamma), rel=1e-5)


@pytest.mark.parametrize("relative", [True, False])
def test_falling_is_never_worth_more_than_staying_alive(relative):
    gamma, r_abs = 0.99, -20.0
    t = AbsorbingStateReward(r_abs, gamma=gamma, relative=relative)
    g = torch.Generator().manual_seed(0)
    for _ in range(200):
        horizon = 300
        k = int(torch.randint(1, 50, (1,), generator=g))
        raw = torch.randn(horizon, generator=g) * 30 - 25  # mostly negative, some far below r_abs
        # trajectory A falls at step k; trajectory B shares the prefix and then lives on,
        # earning whatever (possibly terrible) rewards it gets
        fall = make_batch(k, obs_dim=1, act_dim=1, terminated=torch.arange(k) == k - 1)
        fall["next", "reward"] = raw[:k].unsqueeze(-1)
        live = make_batch(horizon, obs_dim=1, act_dim=1)
        live["next", "reward"] = raw.unsqueeze(-1)
        r_fall = t(fall)["next", "reward"].squeeze(-1)
        r_live = t(live)["next", "reward"].squeeze(-1)
        disc = gamma ** torch.arange(horizon, dtype=torch.float32)
        # living forever: the truncated tail beyond `horizon` is worth at least r_abs per step
        live_value = (disc * r_live).sum() + (0.0 if relative else gamma**horizon * r_abs / (1 - gamma))
        fall_value = (disc[:k] * r_fall).sum()
        assert fall_value <= live_value + 1e-3


@pytest.mark.parametrize("relative", [True, False])
def test_sac_loss_consumes_the_absorbing_reward_without_bootstrap(relative):
    env = make_env(POINT_REACH_ID)
    obs_spec, act_spec = env.observation_spec["observation"], env.action_spec
    actor = make_sac_actor(obs_spec, act_spec, hidden_sizes=(16,))
    qvalue = make_sac_qvalue(obs_spec, act_spec, hidden_sizes=(16,))
    loss, _ = make_sac_loss(actor, qvalue, gamma=0.9, action_spec=act_spec)
    batch = make_batch(8, obs_dim=2, act_dim=2, terminated=torch.ones(8, dtype=torch.bool))
    batch["next", "reward"] = torch.randn(8, 1)
    transformed = AbsorbingStateReward(-3.0, gamma=0.9, floor=False, relative=relative)(batch.clone())
    manual = batch.clone()
    manual["next", "reward"] = batch["next", "reward"] + (3.0 if relative else 0.9 * -3.0 / 0.1)
    torch.manual_seed(1)
    a = loss(transformed)["loss_qvalue"]
    torch.manual_seed(1)
    b = loss(manual)["loss_qvalue"]
    torch.testing.assert_close(a, b)
    # with every transition terminated, the next-state value plays no part: changing the
    # next observations must not change the critic loss
    moved = transformed.clone()
    moved["next", "observation"] = moved["next", "observation"] + 100.0
    torch.manual_seed(1)
    c = loss(moved)["loss_qvalue"]
    torch.testing.assert_close(a, c)


def test_absorbing_bad_input():
    with pytest.raises(ValueError, match="gamma"):
        AbsorbingStateReward(-1.0, gamma=1.0)
    with pytest.raises(ValueError, match="finite"):
        AbsorbingStateReward(float("-inf"))
    with pytest.raises(KeyError, match="terminated"):
        AbsorbingStateReward(-1.0)(make_batch(3).exclude(("next", "terminated")))


@pytest.mark.parametrize("relative", [True, False])
def test_model_selection_charges_a_fall_for_the_steps_it_did_not_live(relative):
    """A policy that falls at once must not outscore one that imitates the whole episode: with an
    all-negative reward the plain episode sum is shorter, so less negative, for the faller."""
    from tensordict import TensorDict
    from torchrl.envs import EnvBase

    from torchrl_ndi.training import evaluate_policy
    from torchrl_ndi.transforms import AbsorbingStateReward

    class Steps(EnvBase):  # falls after `fall_at` steps; every step's (imitation) reward is -1
        def __init__(self, fall_at):
            super().__init__(batch_size=[])
            from torchrl.data import Bounded, Composite, Unbounded
            self.observation_spec = Composite(observation=Unbounded(shape=(1,)))
            self.action_spec = Bounded(-1.0, 1.0, shape=(1,))
            self.reward_spec = Unbounded(shape=(1,))
            self.fall_at, self.t = fall_at, 0

        def _reset(self, td):
            self.t = 0
            return TensorDict(observation=torch.zeros(1), done=torch.zeros(1, dtype=torch.bool),
                              terminated=torch.zeros(1, dtype=torch.bool))

        def _step(self, td):
            self.t += 1
            fell = self.t >= self.fall_at
            return TensorDict(observation=torch.zeros(1), reward=-torch.ones(1), done=torch.tensor([fell]),
                              terminated=torch.tensor([fell]))

        def _set_seed(self, seed):
            pass

    absorbing = AbsorbingStateReward(-2.0, gamma=0.99, floor=False, relative=relative)
    falls = evaluate_policy(Steps(5), None, num_episodes=1, max_steps=100, imitation_reward=absorbing)
    lives = evaluate_policy(Steps(10_000), None, num_episodes=1, max_steps=100, imitation_reward=absorbing)
    assert falls.imitation_returns.item() == pytest.approx(-5 - 2.0 * 95)
    assert lives.imitation_returns.item() == pytest.approx(-100)
    assert lives.imitation_returns.item() > falls.imitation_returns.item()
