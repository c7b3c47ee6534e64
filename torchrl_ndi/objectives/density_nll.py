"""Maximum-likelihood loss of a normalised density model (NDI+MADE, phase 1)."""
from __future__ import annotations

from dataclasses import dataclass

from tensordict import TensorDict, TensorDictBase
from tensordict.nn import dispatch
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule

from torchrl_ndi.density.base import DensityModel

__all__ = ["DensityNLLLoss"]


def read_pairs(tensordict: TensorDictBase, keys, loss_name: str):
    """Fetches ``(observation, action)`` from ``tensordict`` with an error naming a missing key."""
    out = []
    for name in ("observation", "action"):
        key = getattr(keys, name)
        value = tensordict.get(key, None)
        if value is None:
            raise KeyError(
                f"{loss_name} expects the {name} at key {key!r}, which the input tensordict lacks "
                f"(it has {sorted(map(str, tensordict.keys(True, True)))}). "
                f"Use {loss_name}.set_keys({name}=...) to point it elsewhere."
            )
        out.append(value)
    return out


class DensityNLLLoss(LossModule):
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

    @dataclass
    class _AcceptedKeys:
        """Configurable tensordict keys.

        Attributes:
            observation (NestedKey): the expert observation. Defaults to ``"observation"``.
            action (NestedKey): the expert action. Defaults to ``"action"``.
        """

        observation: NestedKey = "observation"
        action: NestedKey = "action"

    default_keys = _AcceptedKeys
    out_keys = ["loss_density"]

    def __init__(self, density: DensityModel) -> None:
        super().__init__()
        if not isinstance(density, DensityModel):
            raise TypeError(f"density must be a DensityModel, got {type(density).__name__}.")
        if not density.is_normalized:
            raise ValueError(
                f"{type(density).__name__} has no normalised log-density, so its likelihood cannot be "
                "maximised; train it with SlicedScoreMatchingLoss instead."
            )
        self.density = density

    @property
    def in_keys(self):
        return [self.tensor_keys.observation, self.tensor_keys.action]

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        observation, action = read_pairs(tensordict, self.tensor_keys, type(self).__name__)
        loss = -self.density.log_prob(observation, action).mean()
        return TensorDict({"loss_density": loss}, batch_size=[])
