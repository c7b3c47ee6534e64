"""GAIL's reward from a discriminator, computed when the replay buffer is sampled."""
from __future__ import annotations

from enum import Enum

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torch.nn import functional as F

from torchrl_ndi.nn.state_action_mlp import StateActionMLP
from torchrl_ndi.transforms.reward_term import RewardMode, RewardTermTransform

__all__ = ["DiscriminatorReward", "DiscriminatorRewardForm"]


class DiscriminatorRewardForm(str, Enum):
    """Which function of the discriminator logit ``l`` is the reward.

    * ``GAIL``: ``-log(1 - D) = softplus(l)``, positive (stable-baselines' GAIL, which the
      paper ran); pair it with absorbing states on early-terminating tasks.
    * ``LOGIT``: ``log D - log(1 - D) = l`` (AIRL's form), either sign.
    """

    GAIL = "gail"
    LOGIT = "logit"


class DiscriminatorReward(RewardTermTransform):
    """Writes the GAIL reward ``softplus(D(s_t, a_t))`` (or the raw logit) per transition.

    Put it on the replay buffer: every sampled batch is scored by the *current*
    discriminator, so off-policy data is never rewarded by a stale one (the classic failure
    of SAC-based GAIL that stores rewards at collection time).

    Args:
        discriminator: a :class:`~torchrl_ndi.agents.StateActionMLP` logit network.

    Keyword Args:
        form: :class:`DiscriminatorRewardForm`. Default ``"gail"``.
        observation_key, action_key: where ``s_t`` and ``a_t`` are read.
        out_key: the reward entry inside ``"next"``. Default ``"reward"``.
        mode: :class:`~torchrl_ndi.transforms.RewardMode`. Default ``"replace"``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.agents import StateActionMLP
        >>> from torchrl_ndi.transforms import DiscriminatorReward
        >>> t = DiscriminatorReward(StateActionMLP(3, 1, hidden_sizes=(8,)))
        >>> batch = TensorDict(observation=torch.randn(4, 3), action=torch.randn(4, 1),
        ...                    next=TensorDict(reward=torch.zeros(4, 1), batch_size=[4]), batch_size=[4])
        >>> bool((t(batch)["next", "reward"] > 0).all())
        True
    """

    def __init__(
        self,
        discriminator: StateActionMLP,
        *,
        form: DiscriminatorRewardForm | str = DiscriminatorRewardForm.GAIL,
        observation_key: NestedKey = "observation",
        action_key: NestedKey = "action",
        out_key: NestedKey = "reward",
        mode: RewardMode | str = RewardMode.REPLACE,
    ) -> None:
        super().__init__(in_keys=[observation_key, action_key], out_key=out_key, mode=mode)
        self.discriminator = discriminator
        self.form = DiscriminatorRewardForm(form)

    @property
    def min_reward(self) -> float:
        """The reward's lower bound (``0`` for the GAIL form, none for the logit)."""
        return 0.0 if self.form is DiscriminatorRewardForm.GAIL else -float("inf")

    def term(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> torch.Tensor:
        with torch.no_grad():
            logit = self.discriminator(self.read(tensordict, self.in_keys[0]), self.read(tensordict, self.in_keys[1]))
        return F.softplus(logit) if self.form is DiscriminatorRewardForm.GAIL else logit
