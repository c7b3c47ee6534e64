"""Loss modules: density fitting (phase 1), the learned MI critic, and the baselines' losses."""
from torchrl_ndi.objectives.density_nll import DensityNLLLoss
from torchrl_ndi.objectives.denoising_score_matching import DenoisingScoreMatchingLoss
from torchrl_ndi.nn.matmul_dtype import default_matmul_dtype
from torchrl_ndi.objectives.fused_sac import FusedSACLoss
from torchrl_ndi.objectives.lockstep_sac import LockstepSACLoss, LockstepSoftUpdate
from torchrl_ndi.objectives.gail import GAILDiscriminatorLoss
from torchrl_ndi.objectives.gradient_penalty import interpolated_gradient_penalty
from torchrl_ndi.objectives.red import REDPredictorLoss
from torchrl_ndi.objectives.nwj_critic import NWJCriticLoss
from torchrl_ndi.objectives.value_dice import ValueDICELoss, orthogonal_regularization
from torchrl_ndi.objectives.score_matching import (
    ProjectionDistribution,
    ScoreMatchingVariant,
    SlicedScoreMatchingLoss,
)

__all__ = ["FusedSACLoss", "LockstepSACLoss", "LockstepSoftUpdate", "default_matmul_dtype", "DensityNLLLoss", "GAILDiscriminatorLoss", "REDPredictorLoss", "NWJCriticLoss", "SlicedScoreMatchingLoss", "DenoisingScoreMatchingLoss", "ScoreMatchingVariant", "ProjectionDistribution",
           "ValueDICELoss", "orthogonal_regularization", "interpolated_gradient_penalty"]
