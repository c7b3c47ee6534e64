"""The paper's metrics (normalised score, imitation KL, sample complexity, IQM aggregates) and reward monitors."""
from torchrl_ndi.metrics.aggregates import AggregateEstimate, interquartile_mean, iqm_with_ci
from torchrl_ndi.metrics.density_support import DensitySupportMetrics
from torchrl_ndi.metrics.imitation_kl import expected_policy_kl, gaussian_kl, policy_kl
from torchrl_ndi.metrics.random_policy import StandardNormalPolicy
from torchrl_ndi.metrics.reward_diagnostic import RewardDiagnostic, RewardGroupStatistics, diagnose_reward
from torchrl_ndi.metrics.sample_efficiency import evaluations_held, steps_to_threshold
from torchrl_ndi.metrics.scores import normalized_score
from torchrl_ndi.metrics.training_episodes import TrainingEpisodes

__all__ = [
    "AggregateEstimate",
    "DensitySupportMetrics",
    "RewardDiagnostic",
    "RewardGroupStatistics",
    "diagnose_reward",
    "StandardNormalPolicy",
    "TrainingEpisodes",
    "expected_policy_kl",
    "gaussian_kl",
    "interquartile_mean",
    "iqm_with_ci",
    "normalized_score",
    "policy_kl",
    "evaluations_held",
    "steps_to_threshold",
]
