"""How NDI's density reward is made from ``log q(s, a)``: the paper's literal reward or a robust shape."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from enum import Enum

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_ndi.data.perturbation import perturb_pairs
from torchrl_ndi.density.base import DensityModel

__all__ = ["ABSORBING_MODES", "RewardShape", "DensityRewardShape", "expert_log_probs"]

#: The robust shape's floor: ``log q`` this many robust spreads below the expert's median. At
#: ``1e6`` spreads a Gaussian-like ``log q`` is about 1400 standard deviations off the expert's
#: support in some direction, so in practice every state an agent reaches sits above it and keeps
#: a slope; the floor only bounds the scale (``-log(1 + 1e6) = -13.8``).
ROBUST_FLOOR_SPREADS = 1e6

#: How :meth:`DensityRewardShape.from_demonstrations` sets the absorbing state's reward.
#:
#: * ``"off_support"`` (default): the lower of ``"perturbed"`` and ``"random"``.
#: * ``"perturbed"``: the median reward of expert pairs perturbed by ``absorbing_noise`` (1)
#:   expert standard deviations: clearly off the expert's support.
#: * ``"random"``: the ``absorbing_quantile`` (5 %) quantile of the rewards of a uniform random
#:   policy's pairs: where an untrained learner is.
#: * ``"floor"``: the reward's floor (every reward is then also clipped at it).
ABSORBING_MODES = ("off_support", "perturbed", "random", "floor")


class RewardShape(str, Enum):
    """Which density reward NDI's phase 2 optimises.

    * ``ROBUST`` (default): ``r = -log(1 + softplus(-z))`` with ``z = (log q - m) / s``, where
      ``m`` is the median of the expert's own ``log q`` and ``s`` a robust spread: the larger of
      the interquartile range / 1.349 of the expert's ``log q`` and the drop of its median when
      the expert's pairs are perturbed by 0.1 expert standard deviations (a near-deterministic
      expert's ``log q`` barely varies, and an interquartile unit alone would put every state
      off its support on the floor). It is monotone in ``log q``, about ``0`` to ``-1`` on the
      expert's pairs, and far from them it falls like ``-log|z|``: a Gaussian-like ``log q``
      that drops as minus a squared distance gives ``-2 log(distance)``, so every state keeps a
      slope toward the expert's support instead of sitting at a flat floor. Bounded below at
      ``z = -1e6`` (``-13.8``).
    * ``LOG``: the paper's literal reward ``log q``, clipped below at a floor, the ``floor_quantile``
      of the expert's ``log q`` minus ``floor_margin`` nats (a quantile, not the minimum: the
      lowest expert pair is often the first step of an episode, hundreds of nats below the rest).
    * ``LOG_STANDARDIZED``: ``LOG`` measured in the robust spread ``s`` from the expert's median
      ``m``: ``(max(log q, floor) - m) / s``. An affine map of ``LOG``, so with absorbing states
      (every episode infinite) it ranks every policy as ``LOG`` does and has the same optimum,
      while SAC's critic fits rewards of order 1 instead of the hundreds of nats an energy
      model's ``log q`` spans per step. The MI term is added in these units, so ``lambda_f``
      weighs it ``s`` times more against ``log q`` than under ``LOG``.
    * ``LOG_SOFT_FLOOR``: ``LOG_STANDARDIZED`` whose floor is a slope instead of a flat line: with
      ``z = (log q - m) / s`` and ``f`` that shape's floor (in spreads), ``r = z`` for ``z >= f``
      and ``r = f - log(1 + f - z)`` below it (continuous, with a continuous slope at ``f``),
      bounded at ``z = f - 1e6``. Above ``f`` it ranks pairs and policies as ``LOG`` does; below
      it, where a learner's first states often sit, it keeps ``ROBUST``'s ``-log`` slope toward
      the expert's support, so those states are not all worth the same.

    The three linear kinds take an optional ceiling (``ceiling_quantile`` of
    :meth:`DensityRewardShape.from_log_probs`): the reward of the expert's ``log q`` at that quantile,
    above which every pair earns the same. Without it these rewards are linear in ``log q`` and have
    no upper bound, and an energy model's unnormalised ``log q`` can rise far above any expert pair's
    at states off the expert's support (Hopper-v5, one demonstration: the last 20 steps before a fall
    18-20 spreads above the expert's median, whose highest pair is at 0.7; ``docs/source/design.rst``);
    a learner then collects that excess instead of imitating. ``ROBUST`` is bounded above at ``0`` already.
    """

    ROBUST = "robust"
    LOG = "log"
    LOG_STANDARDIZED = "log_standardized"
    LOG_SOFT_FLOOR = "log_soft_floor"


def _f32(x: float) -> float:
    """``x`` rounded to float32, so a float32 reward clipped at it equals it exactly."""
    return float(torch.tensor(x, dtype=torch.float32))


def _as_kind(kind: RewardShape | str) -> RewardShape:
    try:
        return RewardShape(kind)
    except ValueError:
        raise ValueError(f"kind must be one of {[k.value for k in RewardShape]}, got {kind!r}.") from None


def _finite_1d(values: torch.Tensor, name: str) -> torch.Tensor:
    x = torch.as_tensor(values, dtype=torch.float64).reshape(-1)
    if x.numel() < 2 or not bool(torch.isfinite(x).all()):
        raise ValueError(f"{name} must hold at least 2 finite values.")
    return x


def robust_center_spread(log_q: torch.Tensor) -> tuple[float, float]:
    """The median of 1-D ``log q`` values and their interquartile range / 1.349 (at least ``1e-3``),
    a standard deviation's robust counterpart."""
    q25, center, q75 = torch.quantile(log_q.double(), torch.tensor([0.25, 0.5, 0.75], dtype=torch.float64,
                                                                  device=log_q.device)).tolist()
    return center, max((q75 - q25) / 1.349, 1e-3)


@torch.no_grad()
def expert_log_probs(
    density: DensityModel,
    demonstrations: TensorDictBase,
    *,
    observation_key: NestedKey = "observation",
    action_key: NestedKey = "action",
) -> torch.Tensor:
    """``log q`` of every expert pair of a flat ``demonstrations`` TensorDict, as a 1-D tensor."""
    for key in (observation_key, action_key):
        if demonstrations.get(key, None) is None:
            raise KeyError(f"The demonstrations have no {key!r} entry (they have "
                           f"{sorted(map(str, demonstrations.keys(True, True)))}); pass observation_key/action_key.")
    with density.scoring():
        log_q = density.log_prob(demonstrations.get(observation_key), demonstrations.get(action_key)).reshape(-1)
    if log_q.numel() < 2:
        raise ValueError(f"Robust statistics of log q need at least 2 expert pairs, got {log_q.numel()}.")
    if not bool(torch.isfinite(log_q).all()):
        raise ValueError("The density gives a non-finite log q on some expert pairs; refit it (lower lr) "
                         "or check the demonstrations for NaN/inf.")
    return log_q


@dataclass(frozen=True)
class DensityRewardShape:
    """A fixed map ``log q -> reward`` and the absorbing state's reward, fitted on the expert's ``log q``.

    Kim et al. ("Imitation with Neural Density Models", NeurIPS 2021) reward ``log q(s, a)``
    and say nothing of its range. ``log q`` of a density fitted on one demonstration spans
    hundreds to tens of thousands of nats off the expert's support, which swamps the critic and
    makes a fall cost far more than any imitation error; see :class:`RewardShape` for the
    shapes and ``docs/source/design.rst`` for why ``ROBUST`` is the default.

    Build it with :meth:`from_demonstrations`; call it on ``log q``.

    Attributes:
        kind: the :class:`RewardShape`.
        center: the expert's median ``log q``.
        spread: the robust spread of the expert's ``log q``: IQR / 1.349, or the drop of the
            median under a small perturbation (:meth:`from_log_probs`) where that is larger, and
            at least ``1e-3``.
        floor: the lowest reward.
        scale: ``ROBUST`` only: the shape is multiplied by it (``floor`` and ``absorbing``
            include it). ``"spread"`` in :meth:`from_log_probs` sets it to ``spread``, so that
            near the expert's median one robust spread of ``log q`` is worth about what it is in
            nats, as in the paper's reward.
        absorbing: the absorbing state's reward (after a fall; see
            :class:`~torchrl_ndi.transforms.AbsorbingStateReward`), chosen by
            :meth:`from_demonstrations`'s ``absorbing`` (:data:`ABSORBING_MODES`).
        knee: ``LOG_SOFT_FLOOR`` only: the reward (in spreads from ``center``) below which the
            shape turns from linear to logarithmic, ``LOG_STANDARDIZED``'s floor.
        ceiling: the highest reward (linear kinds only; ``None``: unbounded above), in the
            reward's units: ``log q`` for ``LOG``, spreads from ``center`` for the other two.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.transforms import DensityRewardShape
        >>> shape = DensityRewardShape.from_log_probs(torch.linspace(-2.0, 2.0, 101))
        >>> r = shape(torch.tensor([0.0, -10.0, -1e4]))
        >>> bool(r[0] > r[1] > r[2] > shape.floor)
        True
    """

    kind: RewardShape
    center: float
    spread: float
    floor: float
    absorbing: float | None = None
    scale: float = 1.0
    knee: float | None = None
    ceiling: float | None = None

    def __post_init__(self) -> None:
        if (self.knee is None) != (self.kind is not RewardShape.LOG_SOFT_FLOOR):
            raise ValueError(f"knee is set for kind {RewardShape.LOG_SOFT_FLOOR.value!r} and only for it "
                             f"(kind {self.kind.value!r}, knee {self.knee}).")
        if self.ceiling is not None:
            if self.kind is RewardShape.ROBUST:
                raise ValueError("The robust shape is bounded above at 0 already: it takes no ceiling.")
            if not self.ceiling > max(self.floor, self.knee if self.knee is not None else self.floor):
                raise ValueError(f"The ceiling ({self.ceiling}) must be above the floor ({self.floor})"
                                 + ("" if self.knee is None else f" and the knee ({self.knee})") + ".")
        if self.absorbing is None:
            object.__setattr__(self, "absorbing", self.floor)
        if self.absorbing < self.floor:
            raise ValueError(f"The absorbing reward ({self.absorbing}) cannot be below the floor ({self.floor}).")

    @property
    def log_q_floor(self) -> float:
        """The ``log q`` at which the reward reaches its floor."""
        if self.kind is RewardShape.LOG:
            return self.floor
        if self.kind is RewardShape.LOG_STANDARDIZED:
            return self.center + self.floor * self.spread
        if self.kind is RewardShape.LOG_SOFT_FLOOR:
            return self.center + (self.knee - ROBUST_FLOOR_SPREADS) * self.spread
        return self.center - ROBUST_FLOOR_SPREADS * self.spread

    @property
    def reward_per_nat(self) -> float:
        """How much reward one nat of ``log q`` is worth at the expert's median ``log q``.

        ``1`` for ``LOG``; ``1 / spread`` for ``LOG_STANDARDIZED`` and ``LOG_SOFT_FLOOR`` (linear
        there); the slope of ``ROBUST`` at ``z = 0``, ``scale * (1/2) / (1 + log 2) / spread``. The
        factor that puts a term measured in nats (an entropy:
        :class:`~torchrl_ndi.transforms.OccupancyEntropyReward`) in the reward's units.
        """
        if self.kind is RewardShape.LOG:
            return 1.0
        if self.kind is RewardShape.ROBUST:
            return self.scale * 0.5 / (1.0 + math.log(2.0)) / self.spread
        return 1.0 / self.spread

    @property
    def absorbing_is_floor(self) -> bool:
        """Whether the absorbing reward is the floor (then every reward may be clipped at it)."""
        return self.absorbing <= self.floor

    @classmethod
    def from_log_probs(
        cls,
        expert_log_q: torch.Tensor,
        *,
        kind: RewardShape | str = RewardShape.ROBUST,
        floor_quantile: float = 0.01,
        floor_margin: float = 20.0,
        scale: float | str = 1.0,
        perturbed_log_q: torch.Tensor | None = None,
        ceiling_quantile: float | None = None,
    ) -> DensityRewardShape:
        """The shape for the given expert ``log q`` values.

        Keyword Args:
            kind: :class:`RewardShape` (or its value).
            floor_quantile: ``LOG``, ``LOG_STANDARDIZED`` and ``LOG_SOFT_FLOOR``: the quantile of the
                expert's ``log q`` the floor (the knee) is measured from. Default ``0.01``.
            floor_margin: ``LOG``, ``LOG_STANDARDIZED`` and ``LOG_SOFT_FLOOR``: nats below that quantile.
                Default ``20``.
            scale: ``ROBUST`` only: a positive factor, or ``"spread"`` (see :attr:`scale`).
                Default ``1.0``.
            perturbed_log_q: ``log q`` of the expert's pairs under a small perturbation. When
                given, the spread is at least the drop of the median from ``expert_log_q`` to
                these: the unit of ``z`` is then never smaller than what a small step off the
                expert costs, however little the expert's own ``log q`` varies.
            ceiling_quantile: ``LOG``, ``LOG_STANDARDIZED`` and ``LOG_SOFT_FLOOR``: the quantile of
                the expert's ``log q`` whose reward is the highest (:attr:`ceiling`), in ``[0.5, 1]``
                (``1``: the expert's highest pair); ``None`` (default): unbounded above, the
                paper's ``log q``.
        """
        kind = _as_kind(kind)
        if not 0.0 <= floor_quantile <= 0.5:
            raise ValueError(f"floor_quantile must be in [0, 0.5], got {floor_quantile}.")
        if not (floor_margin >= 0 and math.isfinite(floor_margin)):
            raise ValueError(f"floor_margin must be a finite number >= 0, got {floor_margin}.")
        log_q = _finite_1d(expert_log_q, "expert_log_q")
        center, spread = robust_center_spread(log_q)
        if perturbed_log_q is not None:
            spread = max(spread, center - float(_finite_1d(perturbed_log_q, "perturbed_log_q").median()))
        if ceiling_quantile is not None and not 0.5 <= ceiling_quantile <= 1.0:
            raise ValueError(f"ceiling_quantile must be in [0.5, 1] or None, got {ceiling_quantile}.")
        if kind is not RewardShape.ROBUST:
            log_floor = float(torch.quantile(log_q, floor_quantile)) - float(floor_margin)
            log_ceiling = None if ceiling_quantile is None else float(torch.quantile(log_q, ceiling_quantile))
            if kind is RewardShape.LOG:
                return cls(kind, center, spread, _f32(log_floor), ceiling=None if log_ceiling is None
                           else _f32(max(log_ceiling, log_floor + 1e-3)))
            knee = _f32((log_floor - center) / spread)
            ceiling = None if log_ceiling is None else _f32(max((log_ceiling - center) / spread, knee + 1e-3))
            if kind is RewardShape.LOG_STANDARDIZED:
                return cls(kind, center, spread, knee, ceiling=ceiling)
            return cls(kind, center, spread, _f32(knee - math.log1p(ROBUST_FLOOR_SPREADS)), knee=knee,
                       ceiling=ceiling)
        if ceiling_quantile is not None:
            raise ValueError("ceiling_quantile is for the linear shapes (log, log_standardized, log_soft_floor); "
                             "the robust shape is bounded above at 0 already.")
        factor = spread if scale == "spread" else scale
        if isinstance(factor, str) or not (factor > 0 and math.isfinite(factor)):
            raise ValueError(f"scale must be a positive number or 'spread', got {scale!r}.")
        floor = _f32(-factor * math.log1p(ROBUST_FLOOR_SPREADS))  # softplus(1e6) is 1e6
        return cls(kind, center, spread, floor, None, float(factor))

    @classmethod
    def from_demonstrations(
        cls,
        density: DensityModel,
        demonstrations: TensorDictBase,
        *,
        kind: RewardShape | str = RewardShape.ROBUST,
        floor_quantile: float = 0.01,
        floor_margin: float = 20.0,
        scale: float | str = 1.0,
        spread_noise: float | None = 0.1,
        ceiling_quantile: float | None = None,
        absorbing: str = "off_support",
        absorbing_noise: float = 1.0,
        absorbing_quantile: float = 0.05,
        random_transitions: TensorDictBase | None = None,
        seed: int = 0,
        observation_key: NestedKey = "observation",
        action_key: NestedKey = "action",
    ) -> DensityRewardShape:
        """:meth:`from_log_probs` of ``density``'s ``log q`` on the expert's own pairs.

        Keyword Args:
            spread_noise: every kind but ``LOG``: the perturbation, in expert standard deviations per
                dimension, whose ``log q`` bounds the spread from below (``perturbed_log_q`` of
                :meth:`from_log_probs`); ``None``: the interquartile spread alone. Default ``0.1``,
                the diagnostic's "near the expert" group.
            ceiling_quantile: the linear kinds' ceiling (:meth:`from_log_probs`). Default ``None``.
            absorbing: one of :data:`ABSORBING_MODES`. Default ``"off_support"``: a fall is worth
                the lower of the perturbed expert's median reward and the random policy's
                ``absorbing_quantile`` reward, so it is never worth more than staying off the
                support, whether the states a random policy reaches lie near the expert's
                (Hopper: its start pose) or far from them (InvertedDoublePendulum), and
                stays within the scale of the rewards a policy collects. ``"floor"`` is many
                times any reward a policy collects, and SAC's critic diverged with it (measured
                in the design notes, "Early termination: absorbing states").
            absorbing_noise: ``"perturbed"``/``"off_support"``: the noise, in expert standard
                deviations per dimension. Default ``1.0``.
            absorbing_quantile: ``"random"``/``"off_support"``: the quantile of the random
                policy's rewards. Default ``0.05``: a fall is worth less than 95 % of a random
                policy's steps.
            random_transitions: the random policy's flat transitions
                (:func:`~torchrl_ndi.data.random_policy_transitions`); needed by ``"random"`` and
                ``"off_support"``.
            seed: seeds the perturbations.

        Raises:
            ValueError: an unknown ``absorbing`` mode, or ``"random"``/``"off_support"`` without
                ``random_transitions``.
        """
        if absorbing not in ABSORBING_MODES:
            raise ValueError(f"absorbing must be one of {ABSORBING_MODES}, got {absorbing!r}.")
        if absorbing in ("random", "off_support") and random_transitions is None:
            raise ValueError(f"absorbing={absorbing!r} reads the random policy's rewards: pass "
                             "random_transitions=torchrl_ndi.data.random_policy_transitions(env), or choose "
                             "absorbing='perturbed' (expert data only).")
        if not 0.0 <= absorbing_quantile <= 0.5:
            raise ValueError(f"absorbing_quantile must be in [0, 0.5], got {absorbing_quantile}.")
        log_q = expert_log_probs(density, demonstrations, observation_key=observation_key, action_key=action_key)
        obs, act = demonstrations.get(observation_key), demonstrations.get(action_key)
        g = torch.Generator(device=obs.device).manual_seed(int(seed))

        def perturbed_log_q(noise: float) -> torch.Tensor:
            with density.scoring():
                return density.log_prob(*perturb_pairs(obs, act, noise, generator=g)).reshape(-1)

        in_spreads = _as_kind(kind) is not RewardShape.LOG
        near = perturbed_log_q(spread_noise) if in_spreads and spread_noise is not None else None
        shape = cls.from_log_probs(log_q, kind=kind, floor_quantile=floor_quantile, floor_margin=floor_margin,
                                   scale=scale, perturbed_log_q=near, ceiling_quantile=ceiling_quantile)
        if absorbing == "floor":
            return shape
        candidates = []
        if absorbing in ("perturbed", "off_support"):
            candidates.append(float(shape(perturbed_log_q(absorbing_noise)).median()))
        if absorbing in ("random", "off_support"):
            with density.scoring():
                r = shape(density.log_prob(random_transitions.get(observation_key).to(obs.device),
                                           random_transitions.get(action_key).to(act.device)).reshape(-1))
            candidates.append(float(torch.quantile(r.double(), absorbing_quantile)))
        return dataclasses.replace(shape, absorbing=max(_f32(min(candidates)), shape.floor))

    def __call__(self, log_q: torch.Tensor) -> torch.Tensor:
        """The reward of each ``log q`` (same shape)."""
        if self.kind is RewardShape.LOG:
            return log_q.clamp(self.log_q_floor, self.ceiling)
        z = (log_q - self.center) / self.spread
        if self.kind is RewardShape.LOG_STANDARDIZED:
            return z.clamp(self.floor, self.ceiling)
        if self.kind is RewardShape.LOG_SOFT_FLOOR:
            soft = self.knee - torch.log1p((self.knee - z).clamp_min(0.0))
            return torch.where(z >= self.knee, z, soft).clamp(self.floor, self.ceiling)
        return (-self.scale * torch.log1p(torch.nn.functional.softplus(-z))).clamp_min(self.floor)
