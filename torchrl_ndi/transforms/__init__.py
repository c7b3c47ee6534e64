"""TorchRL reward transforms: NDI's density and MI rewards, absorbing states, the baselines' rewards."""
from torchrl_ndi.transforms.absorbing import AbsorbingStateReward
from torchrl_ndi.nn.critics import AdaptiveKernelCritic, GaussianKernelCritic, LearnedCritic, MICritic
from torchrl_ndi.transforms.density_reward import DensityReward
from torchrl_ndi.transforms.discriminator_reward import DiscriminatorReward, DiscriminatorRewardForm
from torchrl_ndi.transforms.mi_reward import MIMarginals, MIReward, MIStandardization, mi_reward_terms
from torchrl_ndi.transforms.ndi_reward import density_reward_floor, ndi_reward
from torchrl_ndi.transforms.occupancy_entropy_reward import OccupancyEntropyReward, knn_log_distances
from torchrl_ndi.transforms.per_seed import PerSeedTransform
from torchrl_ndi.transforms.reward_shape import ABSORBING_MODES, DensityRewardShape, RewardShape, expert_log_probs
from torchrl_ndi.transforms.support_reward import SupportReward, median_sigma
from torchrl_ndi.transforms.reward_term import OccupancyScoredTerm, RewardMode, RewardTermTransform

__all__ = [
    "PerSeedTransform",
    "ABSORBING_MODES",
    "AbsorbingStateReward",
    "DensityReward",
    "DensityRewardShape",
    "RewardShape",
    "expert_log_probs",
    "DiscriminatorReward",
    "DiscriminatorRewardForm",
    "SupportReward",
    "median_sigma",
    "AdaptiveKernelCritic",
    "GaussianKernelCritic",
    "LearnedCritic",
    "MICritic",
    "MIReward",
    "MIMarginals",
    "MIStandardization",
    "OccupancyEntropyReward",
    "knn_log_distances",
    "OccupancyScoredTerm",
    "RewardMode",
    "RewardTermTransform",
    "density_reward_floor",
    "mi_reward_terms",
    "ndi_reward",
]
