"""The mutual-information reward ``r_f`` of the SAELBO (NDI, Theorem 2) as a TorchRL transform."""
from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from enum import Enum

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_ndi.nn.critics import AdaptiveKernelCritic, MICritic
from torchrl_ndi.transforms.reward_term import RewardMode, RewardTermTransform, next_key

__all__ = ["MIReward", "MIMarginals", "MIStandardization", "mi_reward_terms"]


def mi_reward_terms(
    critic: MICritic,
    states: torch.Tensor,
    next_states: torch.Tensor,
    *,
    gamma: float,
    marginal_states: torch.Tensor | None = None,
    marginal_next_states: torch.Tensor | None = None,
    standardization: tuple[torch.Tensor, torch.Tensor] | None = None,
) -> torch.Tensor:
    """``r_f`` for each transition of a flat batch (Kim et al., NeurIPS 2021, Eq. 8).

    ``r_f(s_t, s_{t+1}) = gamma f(s_t, s_{t+1}) - (gamma / e) (E[exp f(s~_t, s_{t+1})] + E[exp f(s_t, s~_{t+1})])``.

    Without ``marginal_*`` the expectations are leave-one-out means over the *other*
    transitions of the batch (``j != i``), an unbiased estimate when the batch is drawn
    from the policy's own data. With them, the means run over the given samples.

    Args:
        critic: the critic ``f``.
        states: ``s_t``, shape ``[B, D]``.
        next_states: ``s_{t+1}``, shape ``[B, D]``.

    Keyword Args:
        gamma: the discount of Eq. 8.
        marginal_states, marginal_next_states: samples of the marginals, ``[M, D]`` each.
        standardization: ``(loc, scale)`` to standardise every state with before
            :meth:`~torchrl_ndi.transforms.MICritic.pairwise_standardized`; ``None`` uses the
            critic's own (:meth:`~torchrl_ndi.transforms.MICritic.pairwise`).

    Returns:
        ``r_f`` of shape ``[B]``.
    """
    def pairwise(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        if standardization is None:
            return critic.pairwise(x, y)
        loc, scale = standardization
        return critic.pairwise_standardized((x - loc) / scale, (y - loc) / scale)

    if marginal_states is None:
        b = states.shape[0]
        if b < 2:
            raise ValueError(
                "The MI reward estimates its marginal expectations from the other transitions of "
                f"the batch, which needs at least 2 transitions; got {b}."
            )
        f = pairwise(states, next_states)  # [j, i] = f(s_j, s'_i)
        joint = f.diagonal()  # f(s_i, s'_i)
        exp_f = f.exp()
        diag = exp_f.diagonal()
        over_states = (exp_f.sum(0) - diag) / (b - 1)  # E_{s~}[exp f(s~, s'_i)]
        over_next = (exp_f.sum(1) - diag) / (b - 1)  # E_{s~'}[exp f(s_i, s~')]
    else:
        joint = pairwise(states.unsqueeze(-2), next_states.unsqueeze(-2)).reshape(states.shape[0])
        over_states = pairwise(marginal_states, next_states).exp().mean(0)
        over_next = pairwise(states, marginal_next_states).exp().mean(-1)
    return gamma * joint - (gamma / math.e) * (over_states + over_next)


class MIMarginals(str, Enum):
    """Where :class:`MIReward` draws ``s~_t, s~_{t+1}``, the imitator's state marginals of Eq. 8.

    * ``RECENT`` (default): the last ``memory_size`` transitions written (to the replay
      buffer, by ``extend``; or stepped, on an env): the current policy's recent occupancy,
      which is what the SAELBO's marginals are (the paper: the imitator's own state
      marginals). Before anything was written, the other transitions of the batch.
    * ``BATCH``: the other transitions of the sampled batch (leave-one-out means). On a
      replay buffer that pools every policy of the run since the buffer began.
    """

    RECENT = "recent"
    BATCH = "batch"


class MIStandardization(str, Enum):
    """In which units :class:`MIReward`'s critic measures states.

    * ``MARGINALS``: the per-dimension mean and std of the marginal samples (the current
      policy's own spread), so a fixed kernel critic's ``bandwidth`` is in units of how far the
      policy itself ranges, and ``r_f`` stays of order one wherever the policy is. With the
      expert's statistics instead, a narrow expert (std 0.003 in some coordinates) made
      ``lambda_f * r_f`` reach -28 on random states (median -1.04) against -0.006 on the
      expert's (measured in issue 15): the term then dominates the density reward far from the
      support.
    * ``CRITIC``: the critic's own standardisation (a learned critic is trained in it).
    * ``AUTO`` (default): ``MARGINALS`` for a critic without trainable parameters (the fixed
      :class:`~torchrl_ndi.transforms.GaussianKernelCritic`), ``CRITIC`` otherwise.
    """

    MARGINALS = "marginals"
    CRITIC = "critic"
    AUTO = "auto"


class MIReward(RewardTermTransform):
    """Adds ``lambda_f * r_f(s_t, s_{t+1})``, the MI term of the SAELBO, to the reward.

    Theorem 2 of Kim et al. ("Imitation with Neural Density Models", NeurIPS 2021)
    splits the gradient of the state-action entropy lower bound (SAELBO) into a policy
    entropy reward ``r_pi`` (handled by SAC's entropy bonus) and this reward, Eq. 8::

        r_f = gamma f(s_t, s_{t+1}) - (gamma / e) E[exp f(s~_t, s_{t+1}) + exp f(s_t, s~_{t+1})]

    where ``s~_t, s~_{t+1}`` are drawn from the imitator's own state marginals: by default
    (:class:`MIMarginals` ``RECENT``) a FIFO memory of the last ``memory_size`` transitions,
    filled when a replay buffer's ``extend`` writes them (:meth:`on_write`, which ``extend``
    reaches through the transform's ``inv``) or when an env steps; ``BATCH`` uses the other transitions
    of the sampled batch instead. States are measured in the marginals' own units
    (:class:`MIStandardization`), which keeps ``r_f`` of order one: with the fixed critic,
    ``r_f <= gamma`` always, and ``lambda_f = 0.005`` stays a small regulariser beside the
    density reward.

    ``lambda_f = 0`` adds exactly zero (the critic is not evaluated).

    With an :class:`~torchrl_ndi.transforms.AdaptiveKernelCritic` the critic follows the
    marginals: it is refitted (:meth:`~torchrl_ndi.transforms.AdaptiveKernelCritic.adapt`) on
    ``marginal_samples`` transitions of the memory whenever a twentieth of the memory is new
    (every replay-buffer write of 50 transitions, or every 50 env steps, with the defaults), and
    on the batch itself when the marginals are the batch (on at most ``marginal_samples`` of its
    transitions, drawn uniformly: the fit's cost grows with their square).

    Args:
        critic: an :class:`~torchrl_ndi.transforms.MICritic` (fixed
            :class:`~torchrl_ndi.transforms.GaussianKernelCritic` by default in NDI,
            :class:`~torchrl_ndi.transforms.LearnedCritic` optionally).

    Keyword Args:
        lambda_f: weight of the MI reward; the paper uses ``0.005`` on MuJoCo. Default ``0.005``.
        gamma: the discount of Eq. 8 (use SAC's). Default ``0.99``.
        observation_key: the state key (``s_t`` at the root, ``s_{t+1}`` under ``"next"``).
        out_key: the reward entry, inside ``"next"``. Default ``"reward"``.
        mode: :class:`~torchrl_ndi.transforms.RewardMode`; default ``"add"``, to sum with the
            density reward written before it.
        marginals: :class:`MIMarginals` (or its value). Default ``"recent"``.
        standardization: :class:`MIStandardization` (or its value). Default ``"auto"``.
        memory_size: how many recent transitions stand for the marginals (about one
            1000-step episode of the current policy). Default ``1000``.
        marginal_samples: on a replay buffer, the marginal expectations of each batch are
            means over a fresh uniform subset of this many transitions of the memory (an
            unbiased estimate); an adaptive critic is fitted on at most this many. Default
            ``256``: a fraction of the whole window's cost (``benchmarks/mi_reward_cost.py``, on
            the :doc:`/performance` page).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.transforms import GaussianKernelCritic, MIReward
        >>> t = MIReward(GaussianKernelCritic(3), lambda_f=0.1)
        >>> batch = TensorDict(observation=torch.randn(8, 3),
        ...                    next=TensorDict(observation=torch.randn(8, 3), reward=torch.zeros(8, 1), batch_size=[8]),
        ...                    batch_size=[8])
        >>> t(batch)["next", "reward"].shape
        torch.Size([8, 1])
    """

    def __init__(
        self,
        critic: MICritic,
        *,
        lambda_f: float = 0.005,
        gamma: float = 0.99,
        observation_key: NestedKey = "observation",
        out_key: NestedKey = "reward",
        mode: RewardMode | str = RewardMode.ADD,
        marginals: MIMarginals | str = MIMarginals.RECENT,
        standardization: MIStandardization | str = MIStandardization.AUTO,
        memory_size: int = 1000,
        marginal_samples: int = 256,
    ) -> None:
        if not isinstance(critic, MICritic):
            raise TypeError(f"critic must be an MICritic, got {type(critic).__name__}.")
        if lambda_f < 0:
            raise ValueError(f"lambda_f must be >= 0, got {lambda_f}.")
        if not 0 <= gamma <= 1:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}.")
        if memory_size < 1 or marginal_samples < 1:
            raise ValueError(f"memory_size and marginal_samples must be >= 1, got {memory_size} and {marginal_samples}.")
        super().__init__(in_keys=[observation_key, next_key(observation_key)], out_key=out_key, mode=mode)
        self.critic = critic
        self.lambda_f = float(lambda_f)
        self.gamma = float(gamma)
        self.observation_key = observation_key
        self.memory_size = int(memory_size)
        self.marginal_samples = int(marginal_samples)
        self._fit_generator: torch.Generator | None = None  # the adaptive critic's fit subsets (_fit_sample)
        try:
            self.marginals = MIMarginals(marginals)
            standardization = MIStandardization(standardization)
        except ValueError as err:
            raise ValueError(f"{err}; marginals must be one of {[m.value for m in MIMarginals]} and "
                             f"standardization one of {[m.value for m in MIStandardization]}.") from None
        if standardization is MIStandardization.AUTO:
            trainable = any(p.requires_grad for p in critic.parameters())
            standardization = MIStandardization.CRITIC if trainable else MIStandardization.MARGINALS
        self.standardization = standardization
        self._unfitted = 0  # transitions remembered since an AdaptiveKernelCritic was last fitted
        self.register_buffer("_memory_states", torch.zeros(0, critic.state_dim), persistent=False)
        self.register_buffer("_memory_next", torch.zeros(0, critic.state_dim), persistent=False)

    def _standardization(self, states: torch.Tensor, next_states: torch.Tensor, marginals: dict):
        if self.standardization is MIStandardization.CRITIC:
            return None
        # the marginal samples, or (leave-one-out) the batch itself: at least 2 rows either way
        pool = torch.cat([marginals.get("marginal_states", states), marginals.get("marginal_next_states", next_states)])
        return pool.mean(0), pool.std(0).clamp_min(1e-6)

    def _term(self, states, next_states, **marginals) -> torch.Tensor:
        batch_shape = states.shape[:-1]
        if self.lambda_f == 0.0:
            return torch.zeros(*batch_shape, 1, device=states.device, dtype=states.dtype)
        self.critic.check_states(states)
        self.critic.check_states(next_states)
        flat_s = states.reshape(-1, states.shape[-1])
        flat_n = next_states.reshape(-1, next_states.shape[-1])
        standardization = self._standardization(flat_s, flat_n, marginals)
        if isinstance(self.critic, AdaptiveKernelCritic) and not marginals:
            self._adapt(*self._fit_sample(flat_s, flat_n), standardization)  # the batch is the marginals: fit to it
        with torch.no_grad():
            r_f = mi_reward_terms(self.critic, flat_s, flat_n, gamma=self.gamma,
                                  standardization=standardization, **marginals)
        return (self.lambda_f * r_f).reshape(*batch_shape, 1)

    def reward(
        self,
        states: torch.Tensor,
        next_states: torch.Tensor,
        *,
        marginal_states: torch.Tensor | None = None,
        marginal_next_states: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """``lambda_f * r_f`` of given transitions, shape ``[..., 1]``, outside a pipeline.

        Without ``marginal_*`` the transitions stand for their own marginals (leave-one-out
        means over the others, so give at least 2): the MI term a policy whose occupancy they
        are would be paid, e.g. for :func:`~torchrl_ndi.metrics.diagnose_reward`'s groups.
        Neither reads nor writes the transform's memory, and an
        :class:`~torchrl_ndi.transforms.AdaptiveKernelCritic` is fitted to the marginals (at most
        ``marginal_samples`` of them, drawn uniformly) for this call only (its bandwidth and offset
        are restored after).

        Args:
            states: ``s_t``, shape ``[..., D]``.
            next_states: ``s_{t+1}``, same shape.

        Keyword Args:
            marginal_states, marginal_next_states: samples of the marginals, ``[M, D]`` each
                (both or neither).
        """
        if (marginal_states is None) != (marginal_next_states is None):
            raise ValueError("Give both marginal_states and marginal_next_states, or neither.")
        if states.shape != next_states.shape:
            raise ValueError(f"states and next_states must have one shape, got {tuple(states.shape)} "
                             f"and {tuple(next_states.shape)}.")
        marginals = {} if marginal_states is None else {"marginal_states": marginal_states,
                                                        "marginal_next_states": marginal_next_states}
        with self._critic_restored():
            if marginals and isinstance(self.critic, AdaptiveKernelCritic):
                self._adapt(*self._fit_sample(marginal_states, marginal_next_states),
                            self._standardization(marginal_states, marginal_next_states, {}))
            return self._term(states, next_states, **marginals)

    @contextlib.contextmanager
    def _critic_restored(self) -> Iterator[None]:
        """An :class:`~torchrl_ndi.transforms.AdaptiveKernelCritic`'s fit is put back on leaving."""
        if not isinstance(self.critic, AdaptiveKernelCritic):
            yield
            return
        kept = self.critic.bandwidth, self.critic.offset, self.critic.bound
        try:
            yield
        finally:
            self.critic.bandwidth, self.critic.offset, self.critic.bound = kept

    @contextlib.contextmanager
    def own_marginals(self) -> Iterator[MIReward]:
        """Within it, a scored batch is its own marginals (``MIMarginals.BATCH``): for scoring whole
        episodes of one policy (an evaluation), as the SAELBO scores a policy, by its own occupancy.

        Outside it the marginals are the recent-transition memory: the *training* policy's,
        which a deterministic evaluation policy does not share. Scored against them, a policy that
        freezes in one state earns the critic's largest joint term ``gamma f(s, s)`` at every step
        and is charged little for crowding (the memory's states are spread), so the MI term paid a
        frozen policy most (measured on Hopper-v5 with the adaptive critic at ``lambda_f = 0.1``:
        about ``+0.43`` a step, where its own marginals give it ``-lambda_f gamma``, the least).
        The memory is neither read nor written, and an
        :class:`~torchrl_ndi.transforms.AdaptiveKernelCritic`'s bandwidth and offset, fitted to the
        scored batch inside, are restored on leaving.

        Examples:
            >>> import torch
            >>> from tensordict import TensorDict
            >>> from torchrl_ndi.transforms import AdaptiveKernelCritic, MIReward
            >>> t = MIReward(AdaptiveKernelCritic(3), lambda_f=1.0)
            >>> frozen = TensorDict(observation=torch.ones(50, 3),
            ...                     next=TensorDict(observation=torch.ones(50, 3), reward=torch.zeros(50, 1),
            ...                                     batch_size=[50]), batch_size=[50])
            >>> with t.own_marginals():
            ...     r = t(frozen.clone())["next", "reward"]
            >>> round(float(r.mean()), 2)  # -gamma: a collapsed occupancy earns the least
            -0.99
        """
        kept_marginals = self.marginals
        self.marginals = MIMarginals.BATCH
        try:
            with self._critic_restored():
                yield self
        finally:
            self.marginals = kept_marginals

    def _memory_marginals(self, sampled: bool = False) -> dict:
        n = self._memory_states.shape[0]
        if n == 0:
            return {}
        if sampled and n > self.marginal_samples:
            # a fresh uniform subset of the window each batch: the same expectation, a fixed cost
            idx = torch.randperm(n, device=self._memory_states.device)[: self.marginal_samples]
            return {"marginal_states": self._memory_states[idx], "marginal_next_states": self._memory_next[idx]}
        return {"marginal_states": self._memory_states, "marginal_next_states": self._memory_next}

    def _remember(self, flat_s: torch.Tensor, flat_n: torch.Tensor) -> None:
        self._memory_states = torch.cat([self._memory_states.to(flat_s), flat_s.detach()])[-self.memory_size:]
        self._memory_next = torch.cat([self._memory_next.to(flat_n), flat_n.detach()])[-self.memory_size:]
        if not isinstance(self.critic, AdaptiveKernelCritic):
            return
        self._unfitted += flat_s.shape[0]
        stale = self.critic.bound is None or self._unfitted * 20 >= self.memory_size
        if self._memory_states.shape[0] >= 2 and stale:
            # a twentieth of the marginals is new: re-fit the critic on aligned transitions of the memory
            self._unfitted = 0
            sample = self._memory_marginals(sampled=True)
            s, n = sample["marginal_states"], sample["marginal_next_states"]
            self._adapt(s, n, self._standardization(s, n, {}))

    def _fit_sample(self, s: torch.Tensor, n: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """At most ``marginal_samples`` aligned transitions, drawn uniformly, to fit an adaptive critic on.

        The fit's cost grows with the square of its transitions times the candidate bandwidths: on the
        5000 transitions of an evaluation (5 episodes of 1000 steps) it took 30 times the fixed kernel's
        scoring (``benchmarks/adaptive_critic_eval_cost.py``). A uniform subset keeps the fit's pair
        means unbiased; an evenly spaced one does not, since it drops the pairs of states close in time,
        whose kernel dominates a narrow bandwidth's. The draw uses the transform's own generator, seeded
        once, so scoring is repeatable and an evaluation does not move the training's random stream.
        """
        if s.shape[0] <= self.marginal_samples:
            return s, n
        if self._fit_generator is None or self._fit_generator.device != s.device:
            self._fit_generator = torch.Generator(device=s.device).manual_seed(0)
        idx = torch.randperm(s.shape[0], generator=self._fit_generator, device=s.device)[: self.marginal_samples]
        return s[idx], n[idx]

    def _adapt(self, s: torch.Tensor, n: torch.Tensor, standardization) -> None:
        if s.shape[0] < 2:
            return
        if standardization is None:
            s, n = self.critic.standardize(s), self.critic.standardize(n)
        else:
            loc, scale = standardization
            s, n = (s - loc) / scale, (n - loc) / scale
        self.critic.adapt(s, n)

    def term(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> torch.Tensor:
        """Replay-buffer path: marginals from the recent-transition memory (or the rest of the batch)."""
        states = self.read(tensordict, self.observation_key)
        next_states = self.read(next_tensordict, self.observation_key)
        marginals = self._memory_marginals(sampled=True) if self.marginals is MIMarginals.RECENT else {}
        return self._term(states, next_states, **marginals)

    def on_write(self, transitions: TensorDictBase) -> TensorDictBase:
        """The write-time hook (see :meth:`RewardTermTransform.on_write
        <torchrl_ndi.transforms.RewardTermTransform.on_write>`): the transitions being written
        are the current policy's newest ones, so they become the marginals' memory
        (``MIMarginals.RECENT``)."""
        next_tensordict = transitions.get("next", None)
        if self.marginals is MIMarginals.RECENT and next_tensordict is not None and self.lambda_f > 0:
            states = transitions.get(self.observation_key, None)
            next_states = next_tensordict.get(self.observation_key, None)
            if states is not None and next_states is not None:
                self._remember(states.reshape(-1, states.shape[-1]), next_states.reshape(-1, states.shape[-1]))
        return transitions

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        """Env path: marginals from the FIFO memory of recent transitions."""
        states = self.read(tensordict, self.observation_key)
        next_states = self.read(next_tensordict, self.observation_key)
        flat_s = states.reshape(-1, states.shape[-1])
        flat_n = next_states.reshape(-1, next_states.shape[-1])
        marginals = self._memory_marginals()
        if not marginals and flat_s.shape[0] < 2:
            marginals = {"marginal_states": flat_s, "marginal_next_states": flat_n}
        term = self._term(states, next_states, **marginals)
        self._remember(flat_s, flat_n)
        self._write(next_tensordict, term)
        return next_tensordict

    def extra_repr(self) -> str:
        return (f"lambda_f={self.lambda_f}, gamma={self.gamma}, mode={self.mode.value}, "
                f"marginals={self.marginals.value}, standardization={self.standardization.value}")
