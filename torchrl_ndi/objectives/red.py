"""Random Expert Distillation (RED): fit a predictor to a frozen random network on expert pairs."""
from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import dispatch

from torchrl_ndi.nn.state_action_mlp import StateActionMLP
from torchrl_ndi.objectives.state_action_loss import StateActionLoss

__all__ = ["REDPredictorLoss"]


class REDPredictorLoss(StateActionLoss):
    """``mean ||f_hat(s, a) - f(s, a)||^2`` over expert pairs, with ``f`` frozen.

    RED (Wang et al., ICML 2019), a baseline of Kim et al. (NeurIPS 2021). The target
    ``f`` is a randomly initialised network that never trains: its parameters are frozen
    here (``requires_grad=False``) and it is evaluated under ``no_grad``, so neither this
    loss nor an optimiser built from ``loss.parameters()`` can move it (the original code
    trained the target too, a known bug).

    Args:
        predictor: the trained network ``f_hat``.
        target: the frozen random network ``f`` (same input and output sizes).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.agents import StateActionMLP
        >>> from torchrl_ndi.objectives import REDPredictorLoss
        >>> loss = REDPredictorLoss(StateActionMLP(3, 1, out_features=4), StateActionMLP(3, 1, out_features=4))
        >>> data = TensorDict(observation=torch.randn(8, 3), action=torch.randn(8, 1), batch_size=[8])
        >>> loss(data)["loss_red"].requires_grad, any(p.requires_grad for p in loss.target.parameters())
        (True, False)
    """

    out_keys = ["loss_red"]

    def __init__(self, predictor: StateActionMLP, target: StateActionMLP) -> None:
        super().__init__()
        if predictor.out_features != target.out_features:
            raise ValueError(
                f"predictor and target must have the same output size, got {predictor.out_features} and "
                f"{target.out_features}."
            )
        self.predictor = predictor
        self.target = target.requires_grad_(False)

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        observation, action = self.read_pairs(tensordict)
        with torch.no_grad():
            goal = self.target(observation, action)
        error = (self.predictor(observation, action) - goal).pow(2).sum(-1)
        return TensorDict({"loss_red": error.mean()}, batch_size=[])
