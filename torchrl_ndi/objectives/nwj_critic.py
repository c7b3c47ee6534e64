"""Training loss of a learned MI critic: the NWJ lower bound of ``I(s_{t+1}; s_t)``."""
from __future__ import annotations

import math
from dataclasses import dataclass

from tensordict import TensorDict, TensorDictBase
from tensordict.nn import dispatch
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from torchrl_ndi.nn.critics import MICritic

__all__ = ["NWJCriticLoss"]


class NWJCriticLoss(LossModule):
    """Minus the NWJ bound ``E_p(s,s')[f] - e^{-1} E_p(s)p(s')[exp f]`` on a replay batch.

    Maximising the bound over ``f`` tightens the SAELBO of NDI (Kim et al., NeurIPS
    2021, Eq. 14). Joint pairs are the batch's ``(s_t, s_{t+1})``; product-of-marginals
    pairs are all ``(s_j, s'_i)`` with ``j != i``.

    Args:
        critic: the :class:`~torchrl_ndi.transforms.MICritic` to train.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.objectives import NWJCriticLoss
        >>> from torchrl_ndi.transforms import LearnedCritic
        >>> loss = NWJCriticLoss(LearnedCritic(3, hidden_sizes=(16,)))
        >>> s = torch.randn(8, 3)
        >>> batch = TensorDict(observation=s, next=TensorDict(observation=s + 0.1, batch_size=[8]), batch_size=[8])
        >>> sorted(loss(batch).keys())
        ['loss_critic', 'mi_estimate']
    """

    @dataclass
    class _AcceptedKeys:
        """Configurable tensordict keys.

        Attributes:
            observation (NestedKey): ``s_t``. Defaults to ``"observation"``.
            next_observation (NestedKey): ``s_{t+1}``. Defaults to ``("next", "observation")``.
        """

        observation: NestedKey = "observation"
        next_observation: NestedKey = ("next", "observation")

    default_keys = _AcceptedKeys
    out_keys = ["loss_critic", "mi_estimate"]

    def __init__(self, critic: MICritic) -> None:
        super().__init__()
        if not isinstance(critic, MICritic):
            raise TypeError(f"critic must be an MICritic, got {type(critic).__name__}.")
        self.critic = critic

    @property
    def in_keys(self):
        return [self.tensor_keys.observation, self.tensor_keys.next_observation]

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        s = tensordict.get(self.tensor_keys.observation, None)
        s_next = tensordict.get(self.tensor_keys.next_observation, None)
        if s is None or s_next is None:
            raise KeyError(f"NWJCriticLoss needs {self.in_keys} in the batch.")
        s, s_next = s.reshape(-1, s.shape[-1]), s_next.reshape(-1, s_next.shape[-1])
        b = s.shape[0]
        if b < 2:
            raise ValueError(f"NWJCriticLoss needs a batch of at least 2 transitions, got {b}.")
        f = self.critic.pairwise(s, s_next)
        joint = f.diagonal().mean()
        off_diag = (f.exp().sum() - f.diagonal().exp().sum()) / (b * (b - 1))
        bound = joint - off_diag / math.e
        return TensorDict({"loss_critic": -bound, "mi_estimate": bound.detach()}, batch_size=[])
