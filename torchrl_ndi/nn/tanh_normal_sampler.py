"""A lean collection policy: a tanh-Gaussian actor's actions drawn in plain tensor code."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torchrl.envs.utils import ExplorationType, exploration_type
from torchrl.modules import ProbabilisticActor

from torchrl_ndi.nn.tanh_normal import tanh_normal_actor_parts, tanh_normal_rsample

__all__ = ["TanhNormalSampler"]


class TanhNormalSampler(TensorDictModuleBase):
    """Samples the actions of a :func:`~torchrl_ndi.agents.make_sac_actor` actor, for collectors.

    Under ``ExplorationType.RANDOM`` (what a TorchRL collector sets) it draws
    ``a ~ TanhNormal(loc(s), scale(s))`` -- the same distribution and, for the same torch seed,
    the same draw as the actor -- with the actor's own backbone (the same parameters, so the
    policy the collector runs is always the one being trained) and without building a
    distribution object or a tensordict per layer, so a step costs less than the actor's
    (measured on the :doc:`/performance` page).
    Under any other exploration type it calls the wrapped actor, so evaluation code is unchanged.

    Used by the SAC phase of NDI (Kim et al., "Imitation with Neural Density Models", NeurIPS
    2021) and the SAC-based baselines when collecting.

    Args:
        actor: the tanh-Gaussian ``ProbabilisticActor``. Other structures raise a ``ValueError``
            (collect with the actor itself then).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Bounded
        >>> from torchrl.envs.utils import ExplorationType, set_exploration_type
        >>> from torchrl_ndi.agents import TanhNormalSampler, make_sac_actor
        >>> actor = make_sac_actor(Bounded(-1, 1, (3,)), Bounded(-2, 2, (2,)), hidden_sizes=(8,))
        >>> td = TensorDict(observation=torch.randn(5, 3), batch_size=[5])
        >>> with set_exploration_type(ExplorationType.RANDOM):
        ...     a = TanhNormalSampler(actor)(td)["action"]
        >>> a.shape, bool((a.abs() <= 2).all())
        (torch.Size([5, 2]), True)
    """

    def __init__(self, actor: ProbabilisticActor) -> None:
        super().__init__()
        parts = tanh_normal_actor_parts(actor, fallback="the actor itself as the collector's policy")
        self.actor = actor
        self.in_keys = [parts.observation_key]
        self.out_keys = [parts.action_key]
        self._backbone = parts.backbone
        self._affine = parts.affine()

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if exploration_type() is not ExplorationType.RANDOM:
            return self.actor(tensordict)
        with torch.no_grad():
            loc, scale = self._backbone(tensordict.get(self.in_keys[0]))
            affine = None if self._affine is None else tuple(x.to(loc.device) for x in self._affine)
            action, _ = tanh_normal_rsample(loc, scale, torch.empty_like(loc).normal_(), affine)
        tensordict.set(self.out_keys[0], action)
        return tensordict
