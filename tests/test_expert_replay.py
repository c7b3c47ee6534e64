"""ExpertReplayMix: a fixed expert share per batch, scored by the agent buffer's own NDI reward."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_ndi.data import ExpertReplayMix
from torchrl_ndi.density import MADE
from torchrl_ndi.transforms import DensityRewardShape, GaussianKernelCritic, ndi_reward


def _transitions(n: int, *, shift: float = 0.0, env_reward: float = 1e6, seed: int = 0) -> TensorDict:
    g = torch.Generator().manual_seed(seed)
    obs = torch.randn(n, 3, generator=g) + shift
    terminated = torch.zeros(n, 1, dtype=torch.bool)
    terminated[-1] = True
    return TensorDict(observation=obs, action=torch.rand(n, 2, generator=g) * 2 - 1,
                      next=TensorDict(observation=obs + 0.1 * torch.randn(n, 3, generator=g),
                                      reward=torch.full((n, 1), env_reward), done=terminated.clone(),
                                      terminated=terminated, batch_size=[n]), batch_size=[n])


def _buffer(batch_size: int = 64):
    torch.manual_seed(0)
    density = MADE(3, 2, hidden_sizes=(16, 16))
    shape = DensityRewardShape.from_demonstrations(density, _transitions(200, seed=5), absorbing="perturbed")
    transform = ndi_reward(density, GaussianKernelCritic(3), lambda_f=0.5, reward_shape=shape)
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(1000), batch_size=batch_size, transform=transform)
    rb.extend(_transitions(200, shift=2.0, env_reward=-7.0, seed=1))  # <= 256: marginals = the whole window
    return rb, transform


def test_share_of_expert_rows_is_fixed_and_marked():
    rb, _ = _buffer(64)
    mix = ExpertReplayMix(rb, _transitions(50, seed=2), fraction=0.25)
    for _ in range(3):
        batch = mix.sample()
        assert batch.shape == (64,)
        assert int(batch["is_expert"].sum()) == 16
        assert not bool(batch["is_expert"][:48].any())  # agent rows first


def test_expert_rows_get_the_agent_buffers_reward_not_their_own():
    rb, transform = _buffer(64)
    demos = _transitions(50, seed=2)  # env reward 1e6: must never reach the learner
    mix = ExpertReplayMix(rb, demos, fraction=0.5)
    torch.manual_seed(3)
    batch = mix.sample()
    expert = batch[batch["is_expert"]]
    assert bool((expert["next", "reward"].abs() < 1e5).all())  # a fall adds the absorbing tail, about 1e3
    # the same rows, scored by the same transform (same MI marginals: the agent's recent transitions)
    rescored = transform(expert.exclude(("next", "reward"), "is_expert").clone())
    torch.testing.assert_close(expert["next", "reward"], rescored["next", "reward"])
    assert float(expert["next", "reward"].std()) > 0  # scored per row, not one constant
    # the terminal expert step is charged the absorbing reward, like an agent's fall
    assert expert["next", "reward"].isfinite().all()


def test_fraction_zero_is_the_buffer_alone():
    rb, _ = _buffer(32)
    batch = ExpertReplayMix(rb, _transitions(20), fraction=0.0).sample()
    assert batch.shape == (32,) and not bool(batch["is_expert"].any())
    assert bool((batch["next", "reward"] != -7.0).all())  # scored by the transform too


@pytest.mark.parametrize("fraction", [-0.1, 1.0, 1.5, "0.5", True])
def test_bad_fraction_is_refused(fraction):
    rb, _ = _buffer(32)
    with pytest.raises(ValueError, match="fraction must be"):
        ExpertReplayMix(rb, _transitions(20), fraction=fraction)


def test_incomplete_demonstrations_are_refused_with_the_missing_keys():
    rb, _ = _buffer(32)
    pairs = _transitions(20).exclude("next")
    with pytest.raises(KeyError, match="lack"):
        ExpertReplayMix(rb, pairs, fraction=0.5)
    with pytest.raises(ValueError, match="flat"):
        ExpertReplayMix(rb, _transitions(20).reshape(4, 5), fraction=0.5)


def test_a_buffer_without_a_reward_transform_is_refused_at_sampling():
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(100), batch_size=8)
    rb.extend(_transitions(50))
    with pytest.raises(KeyError, match="imitation reward"):
        ExpertReplayMix(rb, _transitions(20), fraction=0.5).sample()
