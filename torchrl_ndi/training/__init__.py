"""Training-loop pieces shared by the examples: density fitting, evaluation, checkpoints."""
from torchrl_ndi.training.checkpoint import Checkpointer, ReplayBufferState
from torchrl_ndi.training.density_fitting import DensityFitResult, fit_density
from torchrl_ndi.training.evaluation import EvaluationResult, evaluate_policy
from torchrl_ndi.training.sac_updater import SACUpdater

__all__ = ["Checkpointer", "ReplayBufferState", "DensityFitResult", "EvaluationResult", "SACUpdater", "evaluate_policy", "fit_density"]
