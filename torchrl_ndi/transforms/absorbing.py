"""Early termination with a learned reward: the value of the absorbing state after a fall."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.envs.transforms import Transform

__all__ = ["AbsorbingStateReward"]


class AbsorbingStateReward(Transform):
    """Gives termination the value of an absorbing state, so it is neither paid nor hidden.

    Hopper, Walker2d, Ant and Humanoid end an episode when the robot falls. With a
    learned reward of arbitrary sign, masking the bootstrap at termination (SAC's
    default) values the fall at 0 forever: an agent whose rewards are mostly negative --
    as ``log q`` is away from the expert -- is *paid* to fall early. Treating the fall as
    a time-limit truncation instead would *hide* it.

    This transform implements the absorbing-state view of DAC and ValueDICE
    (Kostrikov et al. 2019, 2020) in closed form. After termination the agent sits in
    an absorbing state forever, earning ``absorbing_reward`` each step, so a terminated
    transition's target becomes

    ``r_t + gamma * absorbing_reward / (1 - gamma)``

    with the ``terminated`` flag left set (no bootstrap from the terminal observation:
    the absorbing tail is already in the reward). With ``floor=True`` every other reward
    is clipped from below at ``absorbing_reward``, which guarantees that no way of
    staying alive is worth less than falling: termination is never rewarded. For a
    bounded reward (GAIL's, RED's) ``absorbing_reward`` is its lower bound. For NDI's density
    reward the lower bound is many times what a policy collects, and
    :meth:`DensityRewardShape.from_demonstrations
    <torchrl_ndi.transforms.DensityRewardShape.from_demonstrations>` chooses it from the
    perturbed expert's and a random policy's rewards instead (``absorbing="off_support"``),
    without the clip.

    SAC's entropy bonus is not paid in the absorbing state (as in DAC, where the
    absorbing state's action is irrelevant).

    With ``relative=True`` (the default) the same values are kept in a better-conditioned
    form: every reward is measured from the absorbing reward, ``r_t - absorbing_reward``,
    and a terminated transition earns just that (the absorbing state is then worth 0, so
    masking the bootstrap at termination is exact). Every return of the infinite-horizon
    task, and so every soft Q-value, moves by the same constant
    ``-absorbing_reward / (1 - gamma)``: the optimal policy and every advantage are unchanged.
    What changes is what the critic must fit: in absolute form, on a task where an untrained
    policy falls within a few steps, every Q-value starts near ``absorbing_reward / (1 - gamma)``
    (-1290 for an absorbing reward of -12.9) and the few nats that separate a good action from
    a bad one sit on that offset. In relative form the values start near 0 and grow as the
    policy learns to stay alive, as they do on a task's own reward with its alive bonus. The
    choice rests on that conditioning, not on a measured difference: the runs that diverged
    on InvertedDoublePendulum-v5 did so in both forms, with the MI term's outliers in both
    (``docs/source/design.rst``).

    Place it after the reward terms (last in a :class:`~torchrl.envs.Compose`).

    Args:
        absorbing_reward: reward per step in the absorbing state.

    Keyword Args:
        gamma: the discount used by the loss. Default ``0.99``.
        reward_key: the reward entry inside ``"next"``. Default ``"reward"``.
        terminated_key: the termination flag inside ``"next"``. Default ``"terminated"``.
        floor: clip every reward from below at ``absorbing_reward``. Default ``True``.
        relative: measure every reward from ``absorbing_reward`` (see above). Default ``True``;
            ``False`` gives the absolute form, ``r_t + gamma * absorbing_reward / (1 - gamma)``
            at termination.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.transforms import AbsorbingStateReward
        >>> nxt = TensorDict(reward=torch.tensor([[1.0], [1.0]]),
        ...                  terminated=torch.tensor([[False], [True]]), batch_size=[2])
        >>> absolute = AbsorbingStateReward(-10.0, gamma=0.9, relative=False)
        >>> absolute(TensorDict(next=nxt.clone(), batch_size=[2]))["next", "reward"].squeeze(-1)
        tensor([  1., -89.])
        >>> relative = AbsorbingStateReward(-10.0, gamma=0.9)  # every value 100 higher
        >>> relative(TensorDict(next=nxt.clone(), batch_size=[2]))["next", "reward"].squeeze(-1)
        tensor([11., 11.])
    """

    def __init__(
        self,
        absorbing_reward: float,
        *,
        gamma: float = 0.99,
        reward_key: NestedKey = "reward",
        terminated_key: NestedKey = "terminated",
        floor: bool = True,
        relative: bool = True,
    ) -> None:
        if not 0 <= gamma < 1:
            raise ValueError(f"gamma must be in [0, 1) for the absorbing value to be finite, got {gamma}.")
        if not torch.isfinite(torch.tensor(float(absorbing_reward))):
            raise ValueError(f"absorbing_reward must be finite, got {absorbing_reward}.")
        super().__init__(in_keys=[reward_key, terminated_key], out_keys=[reward_key])
        self.absorbing_reward = float(absorbing_reward)
        self.gamma = float(gamma)
        self.reward_key = reward_key
        self.terminated_key = terminated_key
        self.floor = bool(floor)
        self.relative = bool(relative)

    @property
    def absorbing_value(self) -> float:
        """Value of the absorbing state in absolute form: ``absorbing_reward / (1 - gamma)``.

        In relative form (``relative=True``) it is 0, and every value is this much lower.
        """
        return self.absorbing_reward / (1.0 - self.gamma)

    def _add_absorbing_tail(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        reward = next_tensordict.get(self.reward_key, None)
        terminated = next_tensordict.get(self.terminated_key, None)
        if reward is None or terminated is None:
            missing = self.reward_key if reward is None else self.terminated_key
            raise KeyError(
                f"AbsorbingStateReward needs ('next', {missing!r}), which the tensordict lacks "
                f"(it has {sorted(map(str, next_tensordict.keys(True, True)))})."
            )
        if self.floor:
            reward = reward.clamp_min(self.absorbing_reward)
        if self.relative:
            reward = reward - self.absorbing_reward
        else:
            tail = self.gamma * self.absorbing_value
            reward = torch.where(terminated.reshape(reward.shape), reward + tail, reward)
        next_tensordict.set(self.reward_key, reward)
        return next_tensordict

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        self._add_absorbing_tail(tensordict.get("next"))
        return tensordict

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        if next_tensordict.get(self.reward_key, None) is None:  # reset: no reward yet
            return next_tensordict
        return self._add_absorbing_tail(next_tensordict)

    def extra_repr(self) -> str:
        return (f"absorbing_reward={self.absorbing_reward}, gamma={self.gamma}, floor={self.floor}, "
                f"relative={self.relative}")
