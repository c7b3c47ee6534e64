"""The base of the losses over expert ``(observation, action)`` pairs (density, RED)."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule


__all__ = ["StateActionLoss"]


class StateActionLoss(LossModule):
    """A TorchRL loss that reads ``(observation, action)`` pairs at configurable keys."""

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

    @property
    def in_keys(self):
        return [self.tensor_keys.observation, self.tensor_keys.action]

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass

    def read_pairs(self, tensordict: TensorDictBase) -> tuple[torch.Tensor, torch.Tensor]:
        """``(observation, action)`` from ``tensordict``, with an error naming a missing key."""
        out = []
        for name in ("observation", "action"):
            key = getattr(self.tensor_keys, name)
            value = tensordict.get(key, None)
            if value is None:
                raise KeyError(
                    f"{type(self).__name__} expects the {name} at key {key!r}, which the input tensordict "
                    f"lacks (it has {sorted(map(str, tensordict.keys(True, True)))}). "
                    f"Use {type(self).__name__}.set_keys({name}=...) to point it elsewhere."
                )
            out.append(value)
        return out[0], out[1]
