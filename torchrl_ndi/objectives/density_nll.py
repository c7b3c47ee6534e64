"""Maximum-likelihood loss of a normalised density model (NDI+MADE, phase 1)."""
from __future__ import annotations

from tensordict import TensorDict, TensorDictBase
from tensordict.nn import dispatch

from torchrl_ndi.density.base import DensityModel
from torchrl_ndi.objectives.state_action_loss import StateActionLoss

__all__ = ["DensityNLLLoss"]


class DensityNLLLoss(StateActionLoss):
    """Negative log-likelihood ``-mean log q(s, a)`` of expert pairs.

    The phase-1 objective of NDI+MADE (Kim et al., "Imitation with Neural Density
    Models", NeurIPS 2021, appendix B). Any :class:`~torchrl_ndi.density.DensityModel`
    with an exact log-density (:attr:`~torchrl_ndi.density.DensityModel.is_normalized`)
    can be trained with it.

    Args:
        density: the model to fit.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.density import MADE
        >>> from torchrl_ndi.objectives import DensityNLLLoss
        >>> loss = DensityNLLLoss(MADE(3, 1, hidden_sizes=(16, 16)))
        >>> data = TensorDict(observation=torch.randn(8, 3), action=torch.randn(8, 1), batch_size=[8])
        >>> loss(data)["loss_density"].shape
        torch.Size([])
    """

    out_keys = ["loss_density"]

    def __init__(self, density: DensityModel) -> None:
        super().__init__()
        if not isinstance(density, DensityModel):
            raise TypeError(f"density must be a DensityModel, got {type(density).__name__}.")
        self.density = density
        if not density.is_normalized:
            raise ValueError(
                f"{type(density).__name__} has no normalised log-density, so its likelihood cannot be "
                "maximised; train it with SlicedScoreMatchingLoss instead."
            )

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        observation, action = self.read_pairs(tensordict)
        loss = -self.density.log_prob(observation, action).mean()
        return TensorDict({"loss_density": loss}, batch_size=[])
