"""How a reward transform writes its term: the shared key handling of every reward transform."""
from __future__ import annotations

from enum import Enum

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import Composite, Unbounded

__all__ = ["RewardMode", "write_reward", "add_reward_spec", "next_key"]


class RewardMode(str, Enum):
    """How a reward term reaches its output key.

    * ``REPLACE``: the key is set to the term (e.g. NDI's ``log q`` replaces the env reward).
    * ``ADD``: the term is added to the value already at the key (the key must exist),
      e.g. the MI reward added on top of the density reward.
    """

    REPLACE = "replace"
    ADD = "add"


def next_key(key: NestedKey) -> tuple:
    """``("next", *key)``."""
    return ("next", key) if isinstance(key, str) else ("next", *key)


def write_reward(
    next_tensordict: TensorDictBase, key: NestedKey, term: torch.Tensor, mode: RewardMode, owner: str
) -> None:
    """Writes ``term`` (shape ``[..., 1]``) at ``key`` of ``next_tensordict`` according to ``mode``."""
    if mode is RewardMode.ADD:
        current = next_tensordict.get(key, None)
        if current is None:
            raise KeyError(
                f"{owner} is in mode='add' but there is no reward at {key!r} to add to; put a "
                "transform that writes it first, or use mode='replace'."
            )
        if current.shape != term.shape:
            raise ValueError(
                f"{owner}: the reward at {key!r} has shape {tuple(current.shape)} but the term "
                f"has shape {tuple(term.shape)}."
            )
        term = current + term.to(current.dtype)
    next_tensordict.set(key, term)


def add_reward_spec(reward_spec: Composite, key: NestedKey) -> Composite:
    """Registers an unbounded float reward entry at ``key`` shaped like the env's reward."""
    if key in reward_spec.keys(True, True):
        ref = reward_spec[key]
        reward_spec[key] = Unbounded(shape=ref.shape, device=ref.device, dtype=ref.dtype)
        return reward_spec
    shape, device = (*reward_spec.shape, 1), reward_spec.device
    for leaf in reward_spec.keys(True, True):
        shape, device = reward_spec[leaf].shape, reward_spec[leaf].device
        break
    reward_spec[key] = Unbounded(shape=shape, device=device, dtype=torch.float32)
    return reward_spec
