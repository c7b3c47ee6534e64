"""Replay batches with a fixed share of expert transitions, scored by the agent buffer's own reward."""
from __future__ import annotations

import warnings

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.data import ReplayBuffer
from torchrl.envs.transforms import Compose

__all__ = ["ExpertReplayMix", "ExpertRows"]

_REQUIRED: tuple[NestedKey, ...] = ("observation", "action", ("next", "observation"), ("next", "done"),
                                    ("next", "terminated"))


class ExpertReplayMix:
    """Samples a replay buffer's batches with ``fraction`` of each batch drawn from expert transitions.

    An acceleration that stays within an imitation method's objective (Neural Density Imitation,
    Kim et al., NeurIPS 2021, Table 8 lists BC pretraining as another): the reward is unchanged,
    only the data SAC's critic and actor learn from includes the expert's own transitions,
    off-policy. Every expert row is scored by the *agent buffer's* transform (for NDI,
    :func:`~torchrl_ndi.transforms.ndi_reward`: the same ``shape(log q) + lambda_f r_f`` with the
    same recent-policy marginals and absorbing states), so the expert's environment reward never
    reaches the learner. The split is fixed per batch ("symmetric sampling" at ``fraction=0.5``,
    as in SQIL, Reddy et al. 2020, and RLPD, Ball et al. 2023), not proportional to the buffers'
    sizes: one demonstration of 1,000 steps would otherwise be 0.3 % of a 300k-step buffer.

    Args:
        replay_buffer: the agent's buffer; its ``transform`` (if any) scores both parts.
        demonstrations: flat expert transitions with ``observation``, ``action`` and ``("next",
            "observation" | "done" | "terminated")``; an expert reward in them is dropped.

    Keyword Args:
        fraction: share of each batch from the expert, in ``[0, 1)``; ``0`` samples the buffer alone.
        batch_size: rows per batch; ``None`` uses the buffer's own batch size.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
        >>> from torchrl_ndi.data import ExpertReplayMix
        >>> def transitions(n):
        ...     return TensorDict(observation=torch.randn(n, 3), action=torch.randn(n, 1),
        ...                       next=TensorDict(observation=torch.randn(n, 3), reward=torch.ones(n, 1),
        ...                                       done=torch.zeros(n, 1, dtype=torch.bool),
        ...                                       terminated=torch.zeros(n, 1, dtype=torch.bool),
        ...                                       batch_size=[n]), batch_size=[n])
        >>> from torchrl_ndi.density import MADE
        >>> from torchrl_ndi.transforms import DensityReward
        >>> rb = TensorDictReplayBuffer(storage=LazyTensorStorage(100), batch_size=8,
        ...                             transform=DensityReward(MADE(3, 1, hidden_sizes=(8, 8))))
        >>> _ = rb.extend(transitions(50))
        >>> mix = ExpertReplayMix(rb, transitions(20), fraction=0.25)
        >>> batch = mix.sample()
        >>> batch.shape, int(batch["is_expert"].sum())
        (torch.Size([8]), 2)
        >>> bool((batch["next", "reward"] != 1).all())  # log q, not the expert's own reward
        True
    """

    is_expert_key: NestedKey = "is_expert"

    def __init__(self, replay_buffer: ReplayBuffer, demonstrations: TensorDictBase, *, fraction: float,
                 batch_size: int | None = None) -> None:
        self.batch_size = replay_buffer.batch_size if batch_size is None else int(batch_size)
        self.replay_buffer = replay_buffer
        self.fraction = float(fraction)
        self.expert_rows = expert_rows_per_batch(fraction, self.batch_size)
        self.expert = ExpertRows(demonstrations, getattr(replay_buffer, "transform", None), rows=self.expert_rows)

    @property
    def demonstrations(self) -> TensorDictBase:
        """The expert transitions (with the buffer's write-time terms cached on them)."""
        return self.expert.demonstrations

    def sample(self) -> TensorDictBase:
        """``batch_size`` rows: the agent's first, then the expert's, with a boolean ``is_expert`` entry."""
        agent = sample_agent_rows(self.replay_buffer, self.batch_size - self.expert_rows)
        if self.expert_rows == 0:
            return agent
        return torch.cat([agent, self.expert.sample(agent.get("observation").device)], 0)


def expert_rows_per_batch(fraction: float, batch_size: int | None) -> int:
    """The expert's rows in a batch of ``batch_size``: ``round(fraction * batch_size)``, checked.

    Raises:
        ValueError: ``fraction`` is not in ``[0, 1)``, ``batch_size`` is not positive, or no agent row is left.
    """
    if not isinstance(fraction, (int, float)) or isinstance(fraction, bool) or not 0.0 <= fraction < 1.0:
        raise ValueError(f"fraction must be a number in [0, 1), got {fraction!r}; 0 turns expert replay off.")
    if batch_size is None or batch_size < 1:
        raise ValueError(f"batch_size must be a positive int (or set one on the buffer), got {batch_size!r}.")
    rows = round(float(fraction) * batch_size)
    if fraction > 0 and rows == batch_size:
        raise ValueError(f"fraction={fraction} leaves no agent rows in a batch of {batch_size}.")
    return rows


def sample_agent_rows(replay_buffer: ReplayBuffer, rows: int) -> TensorDictBase:
    """``rows`` transitions sampled (and scored) by the agent's buffer, marked ``is_expert = False``."""
    with warnings.catch_warnings():  # the agent's share differs from the buffer's batch size on purpose
        warnings.filterwarnings("ignore", message="Got conflicting batch_sizes")
        agent = replay_buffer.sample(batch_size=rows)
    agent = agent.select(*_REQUIRED, ("next", "reward"))
    agent.set(ExpertReplayMix.is_expert_key,
              torch.zeros(agent.shape, dtype=torch.bool, device=agent.get("observation").device))
    return agent


class ExpertRows:
    """The expert's share of a replay batch: ``rows`` demonstration transitions drawn uniformly with
    replacement, scored by an agent buffer's ``transform`` and marked ``is_expert = True``.

    The piece :class:`ExpertReplayMix` (one run) and
    :class:`~torchrl_ndi.data.LockstepExpertReplayMix` (one per lock-step seed, each with its
    seed's reward and generator) share. The terms ``transform`` caches at write time (those of
    its parts with a ``cache_key``: a frozen density's reward) are stored on the demonstrations
    once, as the buffer stores them on its own rows; the other parts (the MI term's memory of
    recent agent transitions) run only forward, so they never see the expert's rows.

    Args:
        demonstrations: flat expert transitions (see :class:`ExpertReplayMix`).
        transform: the agent buffer's transform, or ``None``.

    Keyword Args:
        rows: expert rows per batch.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.data import ExpertRows
        >>> from torchrl_ndi.density import MADE
        >>> from torchrl_ndi.transforms import DensityReward
        >>> n, done = 20, torch.zeros(20, 1, dtype=torch.bool)
        >>> demos = TensorDict(observation=torch.randn(n, 3), action=torch.randn(n, 1),
        ...                    next=TensorDict(observation=torch.randn(n, 3), done=done, terminated=done,
        ...                                    batch_size=[n]), batch_size=[n])
        >>> rows = ExpertRows(demos, DensityReward(MADE(3, 1, hidden_sizes=(8, 8))), rows=4)
        >>> batch = rows.sample(torch.device("cpu"), generator=torch.Generator().manual_seed(0))
        >>> batch.shape, bool(batch["is_expert"].all()), batch["next", "reward"].shape
        (torch.Size([4]), True, torch.Size([4, 1]))
    """

    def __init__(self, demonstrations: TensorDictBase, transform, *, rows: int) -> None:
        if demonstrations.batch_dims != 1 or demonstrations.numel() == 0:
            raise ValueError(f"demonstrations must be a non-empty flat TensorDict of transitions, got batch size "
                             f"{tuple(demonstrations.batch_size)}; reshape(-1) a [trajectory, time] one.")
        missing = [k for k in _REQUIRED if demonstrations.get(k, None) is None]
        if missing:
            raise KeyError(f"The demonstrations lack {missing}: expert replay needs whole transitions, e.g. from "
                           "torchrl_ndi.experts.expert_demonstrations or an env.rollout.")
        self.rows = int(rows)
        parts = [] if transform is None else list(transform) if isinstance(transform, Compose) else [transform]
        self.transform = transform if parts else None
        self.demonstrations = demonstrations.select(*_REQUIRED).clone()
        for part in parts:
            if getattr(part, "cache_key", None) is not None:
                self.demonstrations = part.inv(self.demonstrations)

    def sample(self, device: torch.device, generator: torch.Generator | None = None) -> TensorDictBase:
        """``rows`` scored expert transitions on ``device``; indices from ``generator`` (a CPU one) or,
        without it, from torch's global generator on ``device``."""
        if self.demonstrations.device != device:
            self.demonstrations = self.demonstrations.to(device)
        n = self.demonstrations.numel()
        idx = (torch.randint(n, (self.rows,), device=device) if generator is None
               else torch.randint(n, (self.rows,), generator=generator).to(device))
        expert = self.demonstrations[idx]
        if self.transform is not None:
            expert = self.transform(expert)
        if expert.get(("next", "reward"), None) is None:
            raise KeyError("The replay buffer's transform wrote no ('next', 'reward') on expert rows: expert replay "
                           "needs the imitation reward as a transform of the buffer (e.g. ndi_reward).")
        expert = expert.select(*_REQUIRED, ("next", "reward"))
        expert.set(ExpertReplayMix.is_expert_key, torch.ones(expert.shape, dtype=torch.bool, device=device))
        return expert
