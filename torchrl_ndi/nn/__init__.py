"""The networks: SAC actors and critics, state-action MLPs, MI critics, and their building blocks.

The package sits below the losses and transforms that use its networks (``objectives``,
``transforms``, ``agents``); it imports none of them.
"""
from torchrl_ndi.nn.critics import AdaptiveKernelCritic, GaussianKernelCritic, LearnedCritic, MICritic
from torchrl_ndi.nn.discrete_sac_networks import make_discrete_sac_actor, make_discrete_sac_qvalue
from torchrl_ndi.nn.exploration import ModeActor, make_gaussian_exploration_policy
from torchrl_ndi.nn.hidden_sizes import check_hidden_sizes
from torchrl_ndi.nn.initialization import orthogonal_init_
from torchrl_ndi.nn.matmul_dtype import MatmulDtypeChoice, default_matmul_dtype, parse_matmul_dtype
from torchrl_ndi.nn.sac_networks import make_sac_actor, make_sac_qvalue
from torchrl_ndi.nn.standardizer import Standardized, Standardizer, legacy_standardizer_keys
from torchrl_ndi.nn.state_action_mlp import StateActionMLP
from torchrl_ndi.nn.tanh_normal_sampler import TanhNormalSampler

__all__ = [
    "AdaptiveKernelCritic",
    "GaussianKernelCritic",
    "LearnedCritic",
    "MICritic",
    "MatmulDtypeChoice",
    "ModeActor",
    "Standardized",
    "Standardizer",
    "StateActionMLP",
    "TanhNormalSampler",
    "check_hidden_sizes",
    "default_matmul_dtype",
    "legacy_standardizer_keys",
    "make_discrete_sac_actor",
    "make_discrete_sac_qvalue",
    "make_gaussian_exploration_policy",
    "make_sac_actor",
    "make_sac_qvalue",
    "orthogonal_init_",
    "parse_matmul_dtype",
]
