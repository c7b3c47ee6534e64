"""Each lock-step seed's own replay-buffer transform, applied to that seed's rows only."""
from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torch import nn
from torchrl.envs.transforms import Transform

__all__ = ["PerSeedTransform"]


class PerSeedTransform(Transform):
    """Applies transform ``k`` to seed ``k``'s transitions in a lock-step replay buffer.

    A lock-step run (issue 20) keeps ``K`` seeds' transitions in one buffer
    (:func:`~torchrl_ndi.data.make_lockstep_replay_buffer`), but each seed has its own reward:
    its own density model fitted to its own demonstrations, its own MI marginals (the recent
    transitions of *its* policy), its own absorbing reward. This transform holds one
    transform per seed (an :func:`~torchrl_ndi.transforms.ndi_reward`, say) and gives each only
    that seed's rows:

    * on write (``extend``, the inverse pass: the density reward cached, the MI memory
      updated), rows come interleaved (:func:`~torchrl_ndi.data.interleave_seeds`: row
      ``i * K + k`` is seed ``k``'s), and seed ``k``'s are ``rows[k::K]``;
    * on sample (the forward pass: the rewards computed), rows come seed-major
      (:class:`~torchrl_ndi.data.PerSeedSampler`: the first ``B`` are seed 0's).

    The result keeps each layout, so a ``reshape(K, B)`` of a sample still puts seed ``k``'s
    batch in row ``k``. Seed ``k``'s rewards are exactly what its transform gives on its
    transitions alone.

    Part of the lock-step multi-seed runs of NDI (Kim et al., "Imitation with Neural Density
    Models", NeurIPS 2021).

    Args:
        transforms: one transform per seed, in the seeds' row order.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.envs.transforms import RewardScaling
        >>> from torchrl_ndi.transforms import PerSeedTransform
        >>> t = PerSeedTransform([RewardScaling(0.0, 1.0, in_keys=["reward"]),
        ...                       RewardScaling(0.0, 10.0, in_keys=["reward"])])
        >>> t(TensorDict(reward=torch.ones(4, 1), batch_size=[4]))["reward"].flatten().tolist()  # seed-major
        [1.0, 1.0, 10.0, 10.0]
    """

    def __init__(self, transforms: Sequence[Transform]) -> None:
        super().__init__(in_keys=[], out_keys=[])
        transforms = list(transforms)
        if not transforms:
            raise ValueError("PerSeedTransform needs one transform per seed, got none.")
        self.seed_transforms = nn.ModuleList(transforms)

    @property
    def num_seeds(self) -> int:
        return len(self.seed_transforms)

    def _rows(self, tensordict: TensorDictBase, what: str) -> int:
        if tensordict.ndim != 1 or tensordict.shape[0] % self.num_seeds:
            raise ValueError(f"PerSeedTransform splits flat batches of K * n rows between its {self.num_seeds} seeds; "
                             f"got a {what} of batch size {tuple(tensordict.shape)}. Extend the buffer with "
                             "interleave_seeds(data) and sample it with a PerSeedSampler.")
        return tensordict.shape[0] // self.num_seeds

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        n = self._rows(tensordict, "sample")
        rows = tensordict.reshape(self.num_seeds, n)
        return torch.stack([t(rows[k]) for k, t in enumerate(self.seed_transforms)]).reshape(-1)

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        return self.forward(next_tensordict)

    def _inv_call(self, tensordict: TensorDictBase) -> TensorDictBase:
        n = self._rows(tensordict, "write")
        rows = tensordict.reshape(n, self.num_seeds)
        return torch.stack([t.inv(rows[:, k]) for k, t in enumerate(self.seed_transforms)], 1).reshape(-1)
