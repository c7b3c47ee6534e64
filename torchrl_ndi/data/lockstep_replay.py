"""One replay buffer for K lock-step seeds: their transitions interleaved, each seed sampled on its own."""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import Sampler
from torchrl.data.replay_buffers.storages import Storage
from torchrl.envs.transforms import Compose

from torchrl_ndi.data.expert_replay import ExpertRows, sample_agent_rows, expert_rows_per_batch

__all__ = ["LockstepExpertReplayMix", "PerSeedSampler", "interleave_seeds", "make_lockstep_replay_buffer"]


def interleave_seeds(data: TensorDictBase, num_seeds: int) -> TensorDictBase:
    """``[K, n]`` transitions (seed ``k`` in row ``k``, as a batched env of ``K`` copies collects them)
    flattened to ``[n * K]`` rows, row ``i * K + k`` being seed ``k``'s ``i``-th: the layout
    :class:`PerSeedSampler` reads.

    Raises:
        ValueError: ``data`` is not ``[num_seeds, n]``.
    """
    if data.ndim != 2 or data.shape[0] != num_seeds:
        raise ValueError(f"Lock-step transitions come as [K={num_seeds}, n] (one row per seed), got batch size "
                         f"{tuple(data.shape)}.")
    return data.transpose(0, 1).reshape(-1)


class PerSeedSampler(Sampler):
    """Samples ``B`` transitions of *each* of ``K`` seeds, each seed from its own generator.

    The storage holds the seeds' transitions interleaved (:func:`interleave_seeds`: row
    ``i * K + k`` is seed ``k``'s), so every seed has the same number of rows and its ``i``-th
    lies at a fixed place. A draw is seed ``k``'s ``torch.randint(0, n, (B,), generator=g_k)``,
    TorchRL's uniform sampling with replacement within that seed's rows, so a seed's batches do not depend on
    which other seeds share the buffer. Indices come seed-major: ``reshape(K, B)`` of the sample
    puts seed ``k``'s batch in row ``k``, the layout of
    :class:`~torchrl_ndi.objectives.LockstepSACLoss`.

    Used for lock-step multi-seed runs of NDI (Kim et al., "Imitation with Neural Density
    Models", NeurIPS 2021) and its baselines.

    Args:
        generators: one :class:`torch.Generator` per seed (CPU generators: indices are drawn on the CPU).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.data import interleave_seeds, make_lockstep_replay_buffer
        >>> rb = make_lockstep_replay_buffer(num_seeds=2, capacity=100, batch_size=4)
        >>> data = TensorDict(seed=torch.tensor([[0] * 10, [1] * 10]), batch_size=[2, 10])
        >>> _ = rb.extend(interleave_seeds(data, 2))
        >>> rb.sample().reshape(2, 4)["seed"].tolist()
        [[0, 0, 0, 0], [1, 1, 1, 1]]
    """

    def __init__(self, generators: Sequence[torch.Generator]) -> None:
        super().__init__()
        self.generators = list(generators)
        if not self.generators:
            raise ValueError("PerSeedSampler needs one torch.Generator per seed, got none.")
        if any(gen.device.type != "cpu" for gen in self.generators):
            raise ValueError("PerSeedSampler draws indices on the CPU: give it CPU generators "
                             "(the storage may live on any device).")

    @property
    def num_seeds(self) -> int:
        return len(self.generators)

    def sample(self, storage: Storage, batch_size: int) -> tuple[torch.Tensor, dict]:
        k = self.num_seeds
        n_rows = len(storage)
        if n_rows == 0:
            raise RuntimeError("Cannot sample from an empty storage.")
        if batch_size % k or n_rows % k:
            raise ValueError(f"A lock-step buffer of {k} seeds samples batches of K * B rows from K * n rows; got a "
                             f"batch of {batch_size} from {n_rows} rows. Extend it with interleave_seeds(data) and "
                             "give it batch_size = K * B.")
        per_seed, n = batch_size // k, n_rows // k
        rows = torch.stack([torch.randint(0, n, (per_seed,), generator=gen) for gen in self.generators])
        index = rows * k + torch.arange(k).unsqueeze(1)
        return index.reshape(-1), {}

    def _empty(self) -> None:
        pass

    def dumps(self, path) -> None:  # the generators' states travel in state_dict
        ...

    def loads(self, path) -> None:
        ...

    def state_dict(self) -> dict[str, Any]:
        return {"generators": [gen.get_state() for gen in self.generators]}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        states = state_dict["generators"]
        if len(states) != self.num_seeds:
            raise ValueError(f"The saved sampler holds {len(states)} seeds' generators, this one {self.num_seeds}.")
        for gen, state in zip(self.generators, states):
            gen.set_state(state)


def make_lockstep_replay_buffer(
    *,
    num_seeds: int,
    capacity: int,
    batch_size: int,
    generators: Sequence[torch.Generator] | None = None,
    device: torch.device | str = "cpu",
    transform=None,
) -> TensorDictReplayBuffer:
    """A TorchRL replay buffer holding ``capacity`` transitions *per seed* for ``num_seeds`` seeds.

    A :class:`~torchrl.data.TensorDictReplayBuffer` over a :class:`~torchrl.data.LazyTensorStorage`
    of ``num_seeds * capacity`` rows with TorchRL's round-robin writer (so
    :class:`~torchrl_ndi.training.ReplayBufferState` checkpoints it as any other) and a
    :class:`PerSeedSampler`. Extend it with :func:`interleave_seeds` of ``[K, n]`` data; a sample
    is ``K * batch_size`` rows, ``reshape(K, batch_size)`` giving each seed's batch.

    Keyword Args:
        num_seeds: ``K``.
        capacity: transitions kept per seed (the single-run buffer size).
        batch_size: transitions sampled per seed (the single-run batch size).
        generators: one CPU generator per seed; ``None``: seeded ``0 .. K-1``.
        device: where the storage lives.
        transform: the buffer's transform, e.g. a :class:`~torchrl_ndi.transforms.PerSeedTransform`
            of each seed's reward (it sees the interleaved rows on write, the seed-major ones on sample).
    """
    if num_seeds < 1 or capacity < 1 or batch_size < 1:
        raise ValueError(f"num_seeds, capacity and batch_size must be >= 1, got {num_seeds}, {capacity}, {batch_size}.")
    if generators is None:
        generators = [torch.Generator().manual_seed(k) for k in range(num_seeds)]
    sampler = PerSeedSampler(generators)
    if sampler.num_seeds != num_seeds:
        raise ValueError(f"One generator per seed: got {sampler.num_seeds} for {num_seeds} seeds.")
    return TensorDictReplayBuffer(storage=LazyTensorStorage(num_seeds * capacity, device=device), sampler=sampler,
                                  batch_size=num_seeds * batch_size, transform=transform)


class LockstepExpertReplayMix:
    """:class:`~torchrl_ndi.data.ExpertReplayMix` for ``K`` lock-step seeds: each seed's batch holds a
    fixed share of *its own* demonstrations, scored by *its own* reward.

    Samples ``B - E`` rows of each seed from a lock-step buffer
    (:func:`make_lockstep_replay_buffer`, scored there by its
    :class:`~torchrl_ndi.transforms.PerSeedTransform`), then ``E = round(fraction * B)`` rows of
    seed ``k``'s demonstrations, drawn with seed ``k``'s sampling generator (so a seed's batches do
    not depend on which seeds share the buffer, and the sampler's checkpoint covers them) and scored
    by seed ``k``'s transform, exactly as a single run's :class:`~torchrl_ndi.data.ExpertReplayMix`
    scores them (the write-time terms cached on the demonstrations once; the MI memory never sees
    them). An acceleration of Neural Density Imitation (Kim et al., "Imitation with Neural Density
    Models", NeurIPS 2021) that stays within its objective, reported as its own row.

    Args:
        replay_buffer: the lock-step buffer (a :class:`PerSeedSampler`, batch size ``K * B``).
        demonstrations: one flat set of expert transitions per seed, in the seeds' row order.

    Keyword Args:
        fraction: each seed's expert share of its batch, in ``[0, 1)``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.data import LockstepExpertReplayMix, interleave_seeds, make_lockstep_replay_buffer
        >>> def transitions(shape, seed):
        ...     done = torch.zeros(*shape, 1, dtype=torch.bool)
        ...     return TensorDict(observation=torch.full((*shape, 2), float(seed)), action=torch.zeros(*shape, 1),
        ...                       next=TensorDict(observation=torch.zeros(*shape, 2), reward=torch.zeros(*shape, 1),
        ...                                       done=done, terminated=done, batch_size=shape), batch_size=shape)
        >>> from torchrl_ndi.density import MADE
        >>> from torchrl_ndi.transforms import DensityReward, PerSeedTransform
        >>> rewards = PerSeedTransform([DensityReward(MADE(2, 1, hidden_sizes=(8, 8))) for _ in range(2)])
        >>> rb = make_lockstep_replay_buffer(num_seeds=2, capacity=100, batch_size=8, transform=rewards)
        >>> _ = rb.extend(interleave_seeds(transitions((2, 10), 0), 2))
        >>> mix = LockstepExpertReplayMix(rb, [transitions((5,), 7), transitions((5,), 9)], fraction=0.25)
        >>> batch = mix.sample()
        >>> batch.shape, batch["is_expert"].sum(1).tolist()
        (torch.Size([2, 8]), [2, 2])
        >>> batch["observation"][:, -1, 0].tolist()  # each seed's expert rows are its own
        [7.0, 9.0]
    """

    def __init__(self, replay_buffer: TensorDictReplayBuffer, demonstrations: Sequence[TensorDictBase], *,
                 fraction: float) -> None:
        sampler = replay_buffer.sampler
        if not isinstance(sampler, PerSeedSampler):
            raise TypeError(f"LockstepExpertReplayMix samples a lock-step buffer (a PerSeedSampler), got a "
                            f"{type(sampler).__name__}; build it with make_lockstep_replay_buffer, or use "
                            "ExpertReplayMix for a single run.")
        k = sampler.num_seeds
        demonstrations = list(demonstrations)
        if len(demonstrations) != k:
            raise ValueError(f"One demonstration set per seed: got {len(demonstrations)} for {k} seeds.")
        self.replay_buffer = replay_buffer
        self.num_seeds = k
        self.batch_size = replay_buffer.batch_size // k
        self.fraction = float(fraction)
        self.expert_rows = expert_rows_per_batch(fraction, self.batch_size)
        transforms = self._seed_transforms(getattr(replay_buffer, "transform", None), k)
        self.experts = [ExpertRows(demos, transform, rows=self.expert_rows)
                        for demos, transform in zip(demonstrations, transforms)]

    @staticmethod
    def _seed_transforms(transform, k: int) -> list:
        """Each seed's own transform, read off the buffer's per-seed transform (``None`` each without one)."""
        parts = [] if transform is None else list(transform) if isinstance(transform, Compose) else [transform]
        if not parts:
            return [None] * k
        seed_parts = [part for part in parts if hasattr(part, "seed_transforms")]
        if len(parts) != 1 or len(seed_parts) != 1 or len(seed_parts[0].seed_transforms) != k:
            raise ValueError(f"LockstepExpertReplayMix scores each seed's expert rows by that seed's transform: give "
                             f"the buffer a single PerSeedTransform of {k} transforms, got {[type(p).__name__ for p in parts]}.")
        return list(seed_parts[0].seed_transforms)

    def sample(self) -> TensorDictBase:
        """``[K, B]`` rows: seed ``k``'s in row ``k``, its agent rows first, then its expert rows (``is_expert``)."""
        k, agent_rows = self.num_seeds, self.batch_size - self.expert_rows
        agent = sample_agent_rows(self.replay_buffer, k * agent_rows).reshape(k, agent_rows)
        if self.expert_rows == 0:
            return agent
        device = agent.get("observation").device
        expert = torch.stack([rows.sample(device, generator=gen)
                              for rows, gen in zip(self.experts, self.replay_buffer.sampler.generators)])
        return torch.cat([agent, expert], 1)
