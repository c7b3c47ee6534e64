"""The base of the losses over expert ``(observation, action)`` pairs (density, RED)."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.objectives import LossModule


__all__ = ["StateActionLoss", "read_loss_input"]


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
        return read_loss_input(self, tensordict, "observation"), read_loss_input(self, tensordict, "action")


def read_loss_input(loss: LossModule, tensordict: TensorDictBase, name: str, *, hint: str = "") -> torch.Tensor:
    """The entry of ``tensordict`` at ``loss.tensor_keys.<name>``; a missing one is an error naming it.

    Args:
        loss: a loss with an ``_AcceptedKeys`` dataclass.
        tensordict: its input.
        name: the field of ``_AcceptedKeys`` to read.

    Keyword Args:
        hint: appended to the error (how the caller usually fills that key).
    """
    key = getattr(loss.tensor_keys, name)
    value = tensordict.get(key, None)
    if value is None:
        raise KeyError(
            f"{type(loss).__name__} expects the {name} at key {key!r}, which the input tensordict lacks (it has "
            f"{', '.join(sorted(map(str, tensordict.keys(True, True))))}). Use {type(loss).__name__}.set_keys({name}=...) "
            f"to point it elsewhere.{(' ' + hint) if hint else ''}"
        )
    return value
