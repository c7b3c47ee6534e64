"""Where a policy's evaluated pairs lie under the density, measured in the expert's own ``log q``."""
from __future__ import annotations

from typing import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_ndi.density.base import DensityModel
from torchrl_ndi.transforms.reward_shape import DensityRewardShape, expert_log_probs, robust_center_spread

__all__ = ["DensitySupportMetrics"]


class DensitySupportMetrics:
    """Training-time monitor of where the evaluated policy sits under the density model.

    Kim et al. ("Imitation with Neural Density Models", NeurIPS 2021) reward ``log q(s, a)``.
    An energy model's ``log q`` is unnormalised, and off the expert's support it can rise far
    above every expert pair. A learner then collects that excess instead of imitating. On
    Hopper-v5 from one demonstration, the policies that learned to fall spent their last 20 steps
    18-20 robust spreads above the expert's median, while the expert's own highest pair was at
    0.7 (``docs/source/design.rst``, "Density peaks"). The return curve shows only that those
    runs fall. These metrics show why, at every evaluation and without a separate rollout:

    * ``log_q_z_median``: the median over all evaluated pairs of ``z = (log q - center) / spread``,
      the expert's robust units (``0``: the expert's median pair);
    * ``log_q_z_tail``: the mean ``z`` of each episode's last ``tail`` steps, averaged over the
      episodes (where a policy that farms a density peak before it falls is);
    * ``share_above_expert_max``: the share of evaluated pairs whose ``log q`` is above the
      expert's highest (``0`` for a policy on the expert's support; a density peak shows as a
      share well above ``0``).

    Args:
        density: the fitted density model (it is only read, under
            :meth:`~torchrl_ndi.density.DensityModel.scoring`).

    Keyword Args:
        expert_log_q: the density's ``log q`` on the expert's own pairs
            (:func:`~torchrl_ndi.transforms.expert_log_probs`), at least 2 finite values.
        center: the ``log q`` at ``z = 0``. Default: the median of ``expert_log_q``. Pass the
            reward shape's (:class:`~torchrl_ndi.transforms.DensityRewardShape`) to read ``z`` in
            the reward's units.
        spread: the unit of ``z``, ``> 0``. Default: the interquartile range of ``expert_log_q``
            / 1.349 (at least ``1e-3``).
        tail: steps at the end of each episode averaged in ``log_q_z_tail``. Default ``20``.
        observation_key, action_key: where the pairs are read. Defaults ``"observation"``, ``"action"``.
        prefix: put before each metric's name. Default ``"eval/"``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.density import MADE
        >>> from torchrl_ndi.metrics import DensitySupportMetrics
        >>> m = MADE(2, 1, hidden_sizes=(8,))
        >>> pairs = TensorDict(observation=torch.randn(50, 2), action=torch.randn(50, 1), batch_size=[50])
        >>> with m.scoring():
        ...     expert_log_q = m.log_prob(pairs["observation"], pairs["action"])
        >>> support = DensitySupportMetrics(m, expert_log_q=expert_log_q)
        >>> support([pairs])["eval/share_above_expert_max"]
        0.0
    """

    def __init__(
        self,
        density: DensityModel,
        *,
        expert_log_q: torch.Tensor,
        center: float | None = None,
        spread: float | None = None,
        tail: int = 20,
        observation_key: NestedKey = "observation",
        action_key: NestedKey = "action",
        prefix: str = "eval/",
    ) -> None:
        if not isinstance(density, DensityModel):
            raise TypeError(f"density must be a DensityModel, got {type(density).__name__}.")
        log_q = torch.as_tensor(expert_log_q, dtype=torch.float64).reshape(-1)
        if log_q.numel() < 2 or not bool(torch.isfinite(log_q).all()):
            raise ValueError(f"expert_log_q must hold at least 2 finite values, got {log_q.numel()} "
                             f"({int((~torch.isfinite(log_q)).sum())} non-finite).")
        if spread is not None and not spread > 0:
            raise ValueError(f"spread must be > 0, got {spread}.")
        if tail < 1:
            raise ValueError(f"tail must be >= 1, got {tail}.")
        median, iqr_spread = robust_center_spread(log_q)
        self.density = density
        self.center = float(median if center is None else center)
        self.spread = float(iqr_spread if spread is None else spread)
        self.expert_max = float(log_q.max())
        self.tail = int(tail)
        self.observation_key, self.action_key = observation_key, action_key
        self.prefix = prefix

    @classmethod
    def from_demonstrations(
        cls,
        density: DensityModel,
        demonstrations: TensorDictBase,
        *,
        shape: DensityRewardShape | None = None,
        tail: int = 20,
        observation_key: NestedKey = "observation",
        action_key: NestedKey = "action",
        prefix: str = "eval/",
    ) -> DensitySupportMetrics:
        """The monitor for ``density``'s ``log q`` on the expert's pairs (a flat TensorDict).

        With ``shape`` (the run's reward shape), ``z`` is measured from its center in its spread,
        the linear shapes' reward units and the diagnostic's.
        """
        log_q = expert_log_probs(density, demonstrations, observation_key=observation_key, action_key=action_key)
        return cls(density, expert_log_q=log_q, center=None if shape is None else shape.center,
                   spread=None if shape is None else shape.spread, tail=tail, observation_key=observation_key,
                   action_key=action_key, prefix=prefix)

    def log_q(self, pairs: TensorDictBase) -> torch.Tensor:
        """``log q`` of every pair of a TensorDict (flattened to 1-D)."""
        for key in (self.observation_key, self.action_key):
            if pairs.get(key, None) is None:
                raise KeyError(f"The evaluated pairs have no {key!r} entry (they have "
                               f"{sorted(map(str, pairs.keys(True, True)))}); pass observation_key/action_key.")
        with self.density.scoring():
            return self.density.log_prob(pairs.get(self.observation_key), pairs.get(self.action_key)).reshape(-1)

    def __call__(self, episodes) -> dict[str, float]:
        """The metrics of one evaluation.

        Args:
            episodes: an :class:`~torchrl_ndi.training.EvaluationResult` (its ``rollouts``) or a
                sequence of episodes, each a TensorDict of its transitions in time order.
        """
        rollouts: Sequence[TensorDictBase] = getattr(episodes, "rollouts", episodes)
        if len(rollouts) == 0:
            raise ValueError("No episodes to measure: pass at least one rollout.")
        flat = [r.reshape(-1) for r in rollouts]
        log_q = self.log_q(torch.cat(flat, 0)).double()  # one forward for the whole evaluation
        if not bool(torch.isfinite(log_q).all()):
            raise ValueError("The density gives a non-finite log q on some evaluated pairs.")
        z = (log_q - self.center) / self.spread
        tails = torch.stack([zz[-self.tail:].mean() for zz in torch.split(z, [f.shape[0] for f in flat])])
        return {f"{self.prefix}log_q_z_median": float(z.median()),
                f"{self.prefix}log_q_z_tail": float(tails.mean()),
                f"{self.prefix}share_above_expert_max": float((log_q > self.expert_max).double().mean())}
