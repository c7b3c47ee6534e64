"""Loss modules: density fitting (phase 1) and the learned MI critic."""
from torchrl_ndi.objectives.density_nll import DensityNLLLoss
from torchrl_ndi.objectives.nwj_critic import NWJCriticLoss
from torchrl_ndi.objectives.score_matching import (
    ProjectionDistribution,
    ScoreMatchingVariant,
    SlicedScoreMatchingLoss,
)

__all__ = ["DensityNLLLoss", "NWJCriticLoss", "SlicedScoreMatchingLoss", "ScoreMatchingVariant", "ProjectionDistribution"]
