"""The reference random policy of the imitation-KL normalisation."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.modules import ProbabilisticActor

__all__ = ["StandardNormalPolicy"]


class StandardNormalPolicy:
    """A state-independent tanh-Gaussian with pre-squash ``N(0, I)``, shaped like a SAC actor.

    It is the "random policy" of :func:`~torchrl_ndi.metrics.expected_policy_kl`'s
    normalisation: it puts mass on the whole action box, is Gaussian before the squash, so
    its KL to the expert is analytic, and its actions are those of ``actor`` with its
    network outputs replaced by ``loc = 0, scale = 1``.

    Args:
        actor: a tanh-Gaussian :class:`~torchrl.modules.ProbabilisticActor` (its distribution
            and action bounds are reused).
    """

    def __init__(self, actor: ProbabilisticActor) -> None:
        self.actor = actor

    def _params(self, tensordict: TensorDictBase) -> TensorDictBase:
        with torch.no_grad():
            out = self.actor.get_dist_params(tensordict.clone())
        tensordict.set("loc", torch.zeros_like(out["loc"]))
        tensordict.set("scale", torch.ones_like(out["scale"]))
        return tensordict

    def get_dist_params(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self._params(tensordict)

    def __call__(self, tensordict: TensorDictBase) -> TensorDictBase:
        td = self._params(tensordict)
        dist = self.actor.build_dist_from_params(td)
        td.set("action", dist.rsample() if dist.has_rsample else dist.sample())
        return td
