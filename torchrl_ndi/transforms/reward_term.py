"""The base of every reward-term transform: reading its inputs, writing its term, its spec."""
from __future__ import annotations

from contextlib import AbstractContextManager
from enum import Enum
from typing import Protocol, runtime_checkable

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import Composite, Unbounded
from torchrl.envs.transforms import Transform

__all__ = ["OccupancyScoredTerm", "RewardMode", "RewardTermTransform", "write_reward", "add_reward_spec", "next_key"]


class RewardMode(str, Enum):
    """How a reward term reaches its output key.

    * ``REPLACE``: the key is set to the term (e.g. NDI's ``log q`` replaces the env reward).
    * ``ADD``: the term is added to the value already at the key (the key must exist),
      e.g. the MI reward added on top of the density reward.
    """

    REPLACE = "replace"
    ADD = "add"


@runtime_checkable
class OccupancyScoredTerm(Protocol):
    """A reward term that scores a transition against samples of the policy's occupancy.

    Such a term keeps a memory of the policy's recent transitions (the MI term's marginals, the
    occupancy entropy's recent states). Scoring a set of episodes of one policy apart from training
    (an evaluation, a diagnostic) must measure them against themselves instead: within
    ``own_marginals()`` a scored batch is its own occupancy and the memory is neither read nor
    written. :func:`~torchrl_ndi.training.evaluate_policy` enters it for every part of a reward
    that has it. Implemented by :class:`~torchrl_ndi.transforms.MIReward` and
    :class:`~torchrl_ndi.transforms.OccupancyEntropyReward`.
    """

    def own_marginals(self) -> AbstractContextManager: ...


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


class RewardTermTransform(Transform):
    """A transform that computes one reward term per transition and writes it to a reward key.

    Subclasses implement :meth:`term`, which reads the root tensordict (``s_t``, ``a_t``)
    and the ``"next"`` one (``s_{t+1}``). The same code then serves the three TorchRL
    uses: :meth:`forward` on a replay-buffer batch (which holds ``"next"`` nested),
    :meth:`_step` inside a :class:`~torchrl.envs.TransformedEnv`, and a place in
    :class:`~torchrl.envs.Compose`. The output key gets an unbounded float reward spec.

    A term that is a fixed function of the transition alone (``per_transition = True``: a
    frozen density or predictor, not a batch statistic and not a model still in training) can
    be computed once, when the transition is written to a replay buffer, instead of each time
    it is sampled: give it a ``cache_key``. ``ReplayBuffer.extend`` calls the buffer
    transform's ``inv``, whose :meth:`on_write` stores the term at ``cache_key`` beside the raw transition (the
    env's reward is left as it is); at sample time the stored term is written to the reward
    key instead of being recomputed. Rows without it (written before the transform was
    attached, restored from an older checkpoint, or by another buffer) carry no
    :attr:`cache_flag_key` and are computed as usual. The write-time work is :meth:`on_write` (TorchRL's ``extend`` reaches it through
    ``inv``). With batch 256 and one update per env step, each stored transition
    is sampled about 256 times over a run, so this divides the term's cost by about that.

    Args:
        in_keys: the keys read (for TorchRL's bookkeeping and error messages).
        out_key: the reward entry, relative to ``"next"``.
        mode: :class:`RewardMode`.
        cache_key: where a replay buffer stores the term at write time; ``None`` (default) to
            compute it at sample time. Only for ``per_transition`` terms.
    """

    per_transition: bool = False
    """Whether :meth:`term` depends on the transition alone (so that it may be cached)."""

    def __init__(self, *, in_keys, out_key: NestedKey, mode: RewardMode | str,
                 cache_key: NestedKey | None = None) -> None:
        super().__init__(in_keys=in_keys, out_keys=[out_key])
        if cache_key is not None and not self.per_transition:
            raise ValueError(
                f"{type(self).__name__} depends on more than the transition (a batch statistic or a "
                "model still being trained), so its term cannot be cached at write time; use "
                "cache_key=None."
            )
        self.reward_key = out_key
        self.mode = RewardMode(mode)
        self.cache_key = cache_key

    def term(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> torch.Tensor:
        """The reward term, shaped like the reward (``[..., 1]``)."""
        raise NotImplementedError

    def read(self, tensordict: TensorDictBase, key: NestedKey) -> torch.Tensor:
        """``tensordict[key]``, or a KeyError that names the transform, the key and what is there."""
        value = tensordict.get(key, None)
        if value is None:
            raise KeyError(
                f"{type(self).__name__} reads {key!r}, which the tensordict lacks "
                f"(it has {sorted(map(str, tensordict.keys(True, True)))}); set its key arguments."
            )
        return value

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        next_tensordict = tensordict.get("next", None)
        if next_tensordict is None:
            raise KeyError(
                f"{type(self).__name__} on a batch of transitions needs a 'next' sub-tensordict."
            )
        self._write(next_tensordict, self._cached_or_computed_term(tensordict, next_tensordict))
        return tensordict

    @property
    def cache_flag_key(self) -> NestedKey | None:
        """Where a replay buffer marks the rows whose term is stored (``cache_key`` + ``"_cached"``).

        Storages fill an entry they meet for the first time with zeros in the rows written
        before (rows filled before the transform was attached, or restored from an older
        checkpoint), so a stored term alone cannot tell a cached ``0.0`` from a missing one: only
        rows whose flag is set are read from the cache, the others are computed.
        """
        if self.cache_key is None:
            return None
        key = (self.cache_key,) if isinstance(self.cache_key, str) else tuple(self.cache_key)
        return (*key[:-1], f"{key[-1]}_cached")

    def _cached_or_computed_term(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> torch.Tensor:
        if self.cache_key is None:
            return self.term(tensordict, next_tensordict)
        term = tensordict.get(self.cache_key, None)
        flag = tensordict.get(self.cache_flag_key, None)
        if term is None or flag is None:
            return self.term(tensordict, next_tensordict)
        missing = ~flag.reshape(term.shape[:-1])
        if bool(missing.any()):
            rows = tensordict[missing]
            term = term.clone()
            term[missing] = self.term(rows, rows.get("next")).to(term.dtype)
        return term

    def on_write(self, transitions: TensorDictBase) -> TensorDictBase:
        """The write-time hook: what happens when ``transitions`` enter a replay buffer.

        TorchRL's ``ReplayBuffer.extend`` passes the data it writes through its transform's
        ``inv`` (the write-side path of a buffer transform; :meth:`_inv_call` only forwards
        here), so this is where a term that is cached (``cache_key``) is computed, once, and
        stored beside the raw transition with the flag that says it is there. Terms without a
        cache do nothing; :class:`~torchrl_ndi.transforms.MIReward` records the transitions as
        the current policy's marginals. Rows without ``"next"`` (on an env, ``inv`` sees the
        action input of a step) are left alone.
        """
        if self.cache_key is not None:
            next_tensordict = transitions.get("next", None)
            if next_tensordict is not None:
                term = self.term(transitions, next_tensordict)
                transitions.set(self.cache_key, term)
                transitions.set(self.cache_flag_key, torch.ones(term.shape[:-1], dtype=torch.bool, device=term.device))
        return transitions

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        # ReplayBuffer.extend -> transform.inv -> here: the write-time hook, in plain sight as on_write
        return self.on_write(tensordict)

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        self._write(next_tensordict, self.term(tensordict, next_tensordict))
        return next_tensordict

    def _write(self, next_tensordict: TensorDictBase, term: torch.Tensor) -> None:
        write_reward(next_tensordict, self.reward_key, term, self.mode, type(self).__name__)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return next_tensordict  # reset: no transition, no reward

    def transform_reward_spec(self, reward_spec):
        return add_reward_spec(reward_spec, self.reward_key)
