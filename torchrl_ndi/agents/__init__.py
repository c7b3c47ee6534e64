"""Networks and factories shared by NDI and the baselines."""
from torchrl_ndi.agents.discrete_sac import (
    make_discrete_sac_actor,
    make_discrete_sac_loss,
    make_discrete_sac_qvalue,
)
from torchrl_ndi.agents.exploration import ModeActor, make_gaussian_exploration_policy
from torchrl_ndi.agents.initialization import orthogonal_init_
from torchrl_ndi.agents.matmul_dtype import MatmulDtypeChoice, default_matmul_dtype, parse_matmul_dtype
from torchrl_ndi.agents.sac import make_sac_actor, make_sac_loss, make_sac_qvalue
from torchrl_ndi.nn import Standardizer
from torchrl_ndi.agents.state_action_mlp import StateActionMLP
from torchrl_ndi.agents.tanh_normal_sampler import TanhNormalSampler

__all__ = ["make_discrete_sac_actor", "make_discrete_sac_qvalue", "make_discrete_sac_loss", "ModeActor", "make_gaussian_exploration_policy", "orthogonal_init_", "MatmulDtypeChoice", "default_matmul_dtype", "parse_matmul_dtype", "Standardizer", "StateActionMLP", "make_sac_actor", "make_sac_qvalue", "make_sac_loss", "TanhNormalSampler"]
