"""A nearest-neighbour estimate of the state-occupancy entropy's per-state term, as a reward transform."""
from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_ndi.transforms.reward_term import RewardMode, RewardTermTransform, next_key

__all__ = ["OccupancyEntropyReward", "knn_log_distances"]


def knn_log_distances(queries: torch.Tensor, reference: torch.Tensor, *, k: int, min_distance: float) -> torch.Tensor:
    """``log`` of each query's distance to its ``k``-th nearest neighbour among ``reference``.

    A query found in ``reference`` itself (distance exactly 0 to its nearest row) skips that row,
    so a batch scored against a memory that holds it is measured as the rest of the memory sees it;
    further exact duplicates (a frozen policy) count, and every distance is at least
    ``min_distance``.

    Args:
        queries: ``[B, D]``.
        reference: ``[M, D]``, ``M > k``.

    Keyword Args:
        k: the neighbour's rank (``1`` is the nearest).
        min_distance: the smallest distance, so that ``log`` stays finite.

    Returns:
        ``[B]``.
    """
    if reference.shape[0] <= k:
        raise ValueError(f"A k-nearest-neighbour distance needs more than k={k} reference states, "
                         f"got {reference.shape[0]}.")
    nearest = torch.cdist(queries, reference).topk(k + 1, dim=-1, largest=False).values  # ascending
    self_match = nearest[:, 0] == 0
    kth = torch.where(self_match, nearest[:, k], nearest[:, k - 1])
    return kth.clamp_min(min_distance).log()


def _zero_term(states: torch.Tensor) -> torch.Tensor:
    """A zero term, ``[..., 1]``, for a batch of states ``[..., D]``."""
    return states.new_zeros(*states.shape[:-1], 1)


class OccupancyEntropyReward(RewardTermTransform):
    """Adds ``weight * unit * D * (log eps_k(s_{t+1}) - c)``: the state-occupancy entropy, per state visited.

    NDI (Kim et al., "Imitation with Neural Density Models", NeurIPS 2021) maximises
    ``E[log q(s, a)] + H(rho_pi)``, the occupancy entropy in nats beside ``log q`` in nats: the
    reverse KL from the imitator's occupancy to the expert's density, up to a constant. The paper
    estimates ``H(rho_pi(s))`` by its SAELBO (policy entropy plus ``lambda_f`` times an MI term,
    :class:`~torchrl_ndi.transforms.MIReward`), a lower bound. This transform estimates it
    directly, with the Kozachenko-Leonenko nearest-neighbour estimator (Kozachenko & Leonenko,
    1987; used as an exploration reward by Liu & Abbeel, "Behavior From the Void", NeurIPS 2021):
    with ``eps_k(s)`` the distance from ``s`` to its ``k``-th nearest neighbour among ``M``
    samples of the occupancy in ``D`` dimensions,
    ``H ~ D * mean log eps_k + log V_D + psi(M) - psi(k)``, so each state's share is
    ``D * log eps_k(s)`` plus a constant.

    The constant is chosen so that the expert's own occupancy earns 0 (``c``: the median
    ``log eps_k`` of the expert's states among ``memory_size`` of themselves, :meth:`fit_expert`):
    a policy as spread as the expert gains nothing, a policy that collapses onto a few states
    (standing still) pays for it, and an absorbing state after a fall (worth 0 in
    :class:`~torchrl_ndi.transforms.AbsorbingStateReward`'s relative form) is worth the expert's
    level, so the term never makes a fall attractive by itself. States are measured in the
    expert's standard deviations, the samples of the occupancy are the last ``memory_size``
    states written (the current policy's, as :class:`~torchrl_ndi.transforms.MIMarginals`
    ``RECENT``), and ``unit`` converts nats to the density reward's units
    (:attr:`~torchrl_ndi.transforms.DensityRewardShape.reward_per_nat`), so ``weight = 1`` is
    the paper's objective with the entropy measured, not bounded.

    Args:
        state_dim: ``D``.

    Keyword Args:
        weight: the entropy's weight in nats against ``log q``'s. Default ``1.0`` (the objective's).
        unit: reward per nat of the density reward (``1`` for the literal ``log q``). Default ``1.0``.
        k: the neighbour's rank. Default ``5``.
        memory_size: how many recent states stand for the occupancy, and how many of the
            expert's the center is measured among. Default ``1000``.
        min_distance: the smallest distance, in expert standard deviations (a frozen policy's
            repeated states). Default ``1e-3``.
        observation_key: the state key (read under ``"next"``).
        out_key: the reward entry, inside ``"next"``. Default ``"reward"``.
        mode: :class:`~torchrl_ndi.transforms.RewardMode`; default ``"add"``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.transforms import OccupancyEntropyReward
        >>> t = OccupancyEntropyReward(3, weight=0.1)
        >>> t = t.fit_expert(torch.randn(500, 3))
        >>> def batch(states):
        ...     n = states.shape[0]
        ...     return TensorDict(observation=states, next=TensorDict(observation=states, reward=torch.zeros(n, 1),
        ...                       batch_size=[n]), batch_size=[n])
        >>> spread = t(batch(torch.randn(300, 3)))["next", "reward"].mean()
        >>> collapsed = t(batch(0.01 * torch.randn(300, 3)))["next", "reward"].mean()
        >>> bool(spread > collapsed)
        True
    """

    def __init__(
        self,
        state_dim: int,
        *,
        weight: float = 1.0,
        unit: float = 1.0,
        k: int = 5,
        memory_size: int = 1000,
        min_distance: float = 1e-3,
        observation_key: NestedKey = "observation",
        out_key: NestedKey = "reward",
        mode: RewardMode | str = RewardMode.ADD,
    ) -> None:
        if state_dim < 1:
            raise ValueError(f"state_dim must be >= 1, got {state_dim}.")
        for name, value in (("weight", weight), ("unit", unit), ("min_distance", min_distance)):
            if not (value >= 0 and math.isfinite(value)):
                raise ValueError(f"{name} must be a finite number >= 0, got {value}.")
        if min_distance == 0:
            raise ValueError("min_distance must be > 0, so that log eps_k stays finite.")
        if k < 1 or memory_size <= k:
            raise ValueError(f"need k >= 1 and memory_size > k, got k={k}, memory_size={memory_size}.")
        super().__init__(in_keys=[next_key(observation_key)], out_key=out_key, mode=mode)
        self.state_dim = int(state_dim)
        self.weight = float(weight)
        self.unit = float(unit)
        self.k = int(k)
        self.memory_size = int(memory_size)
        self.min_distance = float(min_distance)
        self.observation_key = observation_key
        self.register_buffer("loc", torch.zeros(state_dim))
        self.register_buffer("scale", torch.ones(state_dim))
        self.register_buffer("center", torch.zeros(()))
        self.register_buffer("fitted", torch.zeros((), dtype=torch.bool))
        self.register_buffer("_memory", torch.zeros(0, state_dim), persistent=False)
        self._own_occupancy = False

    @torch.no_grad()
    def fit_expert(self, expert_states: torch.Tensor, *, seed: int = 0) -> OccupancyEntropyReward:
        """Measures states in the expert's units and sets ``c``, the expert's median ``log eps_k``.

        Args:
            expert_states: ``[N, D]``, ``N > k``; ``memory_size`` of them (drawn with ``seed``)
                stand for the expert's occupancy, as many as the policy's memory holds.
        """
        x = self._check(expert_states).reshape(-1, self.state_dim)
        if x.shape[0] <= self.k:
            raise ValueError(f"fit_expert needs more than k={self.k} expert states, got {x.shape[0]}.")
        self.loc = x.mean(0)
        self.scale = x.std(0).clamp_min(1e-6)
        z = (x - self.loc) / self.scale
        g = torch.Generator(device="cpu").manual_seed(int(seed))
        pick = torch.randperm(z.shape[0], generator=g)[: self.memory_size].to(z.device)
        reference = z[pick]
        self.center = knn_log_distances(reference, reference, k=self.k, min_distance=self.min_distance).median()
        self.fitted = torch.ones((), dtype=torch.bool, device=self.fitted.device)
        return self

    def _check(self, states: torch.Tensor) -> torch.Tensor:
        if states.shape[-1] != self.state_dim:
            raise ValueError(f"OccupancyEntropyReward was built for {self.state_dim}-dimensional states, "
                             f"got shape {tuple(states.shape)}.")
        if not bool(torch.isfinite(states).all()):
            raise ValueError("OccupancyEntropyReward got non-finite states.")
        return states

    def _term(self, next_states: torch.Tensor, reference: torch.Tensor | None) -> torch.Tensor:
        if not bool(self.fitted):
            raise RuntimeError("OccupancyEntropyReward has no expert reference: call fit_expert(expert_states) first.")
        batch_shape = next_states.shape[:-1]
        if self.weight == 0.0:
            return _zero_term(next_states)
        z = (self._check(next_states).reshape(-1, self.state_dim) - self.loc) / self.scale
        ref = z if reference is None or reference.shape[0] <= self.k else reference
        if ref.shape[0] <= self.k:
            raise ValueError(f"The occupancy entropy needs more than k={self.k} states to compare with: the "
                             f"batch has {ref.shape[0]} and the memory fewer.")
        log_eps = knn_log_distances(z, ref, k=self.k, min_distance=self.min_distance)
        r = self.weight * self.unit * self.state_dim * (log_eps - self.center)
        return r.reshape(*batch_shape, 1).to(next_states.dtype)

    @torch.no_grad()
    def reward(self, next_states: torch.Tensor, *, occupancy_states: torch.Tensor | None = None) -> torch.Tensor:
        """The term of given states, shape ``[..., 1]``, outside a pipeline.

        Args:
            next_states: ``s_{t+1}``, ``[..., D]``.

        Keyword Args:
            occupancy_states: samples of the occupancy to measure them against, ``[M, D]``
                (``memory_size`` of them drawn at random if more); ``None``: the states themselves.
                Neither reads nor writes the memory.
        """
        pool = (next_states if occupancy_states is None else self._check(occupancy_states)).reshape(-1, self.state_dim)
        pool = pool[torch.randperm(pool.shape[0], device=pool.device)[: self.memory_size]]
        return self._term(next_states, (pool - self.loc) / self.scale)

    @contextlib.contextmanager
    def own_marginals(self) -> Iterator[OccupancyEntropyReward]:
        """Within it, a scored batch is its own occupancy (``memory_size`` of its states drawn at random):
        for scoring whole episodes of one policy (an evaluation), as
        :meth:`MIReward.own_marginals <torchrl_ndi.transforms.MIReward.own_marginals>` does. The
        memory is neither read nor written."""
        kept = self._own_occupancy
        self._own_occupancy = True
        try:
            yield self
        finally:
            self._own_occupancy = kept

    def _remember(self, next_states: torch.Tensor) -> None:
        z = (next_states.detach().reshape(-1, self.state_dim) - self.loc) / self.scale
        self._memory = torch.cat([self._memory.to(z), z])[-self.memory_size:]

    def term(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> torch.Tensor:
        """Replay-buffer path: each sampled state against the memory of recent states."""
        states = self.read(next_tensordict, self.observation_key)
        if self._own_occupancy:
            return self.reward(states)
        with torch.no_grad():
            return self._term(states, self._memory)

    def on_write(self, transitions: TensorDictBase) -> TensorDictBase:
        """The write-time hook: the states being written are the current policy's newest, the memory."""
        next_tensordict = transitions.get("next", None)
        states = None if next_tensordict is None else next_tensordict.get(self.observation_key, None)
        if states is not None and self.weight > 0:
            self._remember(self._check(states))
        return transitions

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        """Env path: the state against the memory of the states stepped before it."""
        states = self.read(next_tensordict, self.observation_key)
        with torch.no_grad():
            term = self._term(states, self._memory) if self._memory.shape[0] > self.k else _zero_term(states)
        if self.weight > 0:
            self._remember(states)
        self._write(next_tensordict, term)
        return next_tensordict

    def extra_repr(self) -> str:
        return (f"state_dim={self.state_dim}, weight={self.weight}, unit={self.unit}, k={self.k}, "
                f"memory_size={self.memory_size}, mode={self.mode.value}")
