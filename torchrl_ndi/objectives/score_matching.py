"""Sliced score matching (Song et al., UAI 2019) for energy-based density models (NDI+EBM)."""
from __future__ import annotations

from enum import Enum

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import dispatch

from torchrl_ndi.density.base import DensityModel
from torchrl_ndi.objectives.state_action_loss import StateActionLoss

__all__ = ["SlicedScoreMatchingLoss", "ScoreMatchingVariant", "ProjectionDistribution"]


class ScoreMatchingVariant(str, Enum):
    """Which sliced score matching objective to minimise.

    * ``SSM``: ``E[v^T (grad s) v + 1/2 (v^T s)^2]`` (Song et al., 2019).
    * ``SSM_VR``: the variance-reduced form ``E[v^T (grad s) v + 1/2 ||s||^2]``, valid when
      ``E[v v^T] = I`` (Gaussian or Rademacher projections).
    """

    SSM = "ssm"
    SSM_VR = "ssm_vr"


class ProjectionDistribution(str, Enum):
    """Distribution of the random projection vectors ``v``: ``GAUSSIAN`` or ``RADEMACHER``."""

    GAUSSIAN = "gaussian"
    RADEMACHER = "rademacher"


class SlicedScoreMatchingLoss(StateActionLoss):
    """Sliced score matching loss of a density model, on standardised ``(s, a)``.

    The score ``s(z) = grad_z log q(z)`` is taken by autograd of the model's
    :meth:`~torchrl_ndi.density.DensityModel.log_prob_standardized`, so no
    normalising constant is needed; it is the phase-1 objective of NDI+EBM (Kim et al.,
    "Imitation with Neural Density Models", NeurIPS 2021). The default variant and
    projection (variance-reduced, one Gaussian projection per sample) are those of the
    reference implementation of Song et al.

    Args:
        density: the model to fit (typically :class:`~torchrl_ndi.density.EnergyModel`).

    Keyword Args:
        variant: :class:`ScoreMatchingVariant` (or its string value). Default ``"ssm_vr"``.
        projection: :class:`ProjectionDistribution` (or its string value). Default ``"gaussian"``.
        num_projections: projections per sample. Default ``1``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.density import EnergyModel
        >>> from torchrl_ndi.objectives import SlicedScoreMatchingLoss
        >>> loss = SlicedScoreMatchingLoss(EnergyModel(3, 1, hidden_sizes=(16, 16)))
        >>> data = TensorDict(observation=torch.randn(8, 3), action=torch.randn(8, 1), batch_size=[8])
        >>> loss(data)["loss_ssm"].requires_grad
        True
    """

    out_keys = ["loss_ssm"]

    def __init__(
        self,
        density: DensityModel,
        *,
        variant: ScoreMatchingVariant | str = ScoreMatchingVariant.SSM_VR,
        projection: ProjectionDistribution | str = ProjectionDistribution.GAUSSIAN,
        num_projections: int = 1,
    ) -> None:
        super().__init__()
        if not isinstance(density, DensityModel):
            raise TypeError(f"density must be a DensityModel, got {type(density).__name__}.")
        self.density = density
        try:
            self.variant = ScoreMatchingVariant(variant)
            self.projection = ProjectionDistribution(projection)
        except ValueError as err:
            raise ValueError(
                f"{err}; variant must be one of {[v.value for v in ScoreMatchingVariant]} and projection "
                f"one of {[p.value for p in ProjectionDistribution]}."
            ) from None
        if num_projections < 1:
            raise ValueError(f"num_projections must be >= 1, got {num_projections}.")
        self.num_projections = int(num_projections)

    def _projections(self, z: torch.Tensor) -> torch.Tensor:
        v = torch.randn_like(z)
        if self.projection is ProjectionDistribution.RADEMACHER:
            v = v.sign()
        return v

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        observation, action = self.read_pairs(tensordict)
        z = self.density.standardize(observation, action).detach()
        z = z.unsqueeze(0).expand(self.num_projections, *z.shape).reshape(-1, z.shape[-1])
        z.requires_grad_(True)
        log_q = self.density.log_prob_standardized(z)
        (score,) = torch.autograd.grad(log_q.sum(), z, create_graph=True)
        v = self._projections(z)
        score_v = (score * v).sum(-1)
        (grad_score_v,) = torch.autograd.grad(score_v.sum(), z, create_graph=True)
        trace_term = (grad_score_v * v).sum(-1)
        if self.variant is ScoreMatchingVariant.SSM_VR:
            norm_term = 0.5 * (score**2).sum(-1)
        else:
            norm_term = 0.5 * score_v**2
        loss = (trace_term + norm_term).mean()
        return TensorDict({"loss_ssm": loss}, batch_size=[])
