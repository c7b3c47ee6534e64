"""SAC agents: the losses and target updaters of NDI's learner and of Room World's discrete learner.

Their networks live in :mod:`torchrl_ndi.nn` and are re-exported here, so
``from torchrl_ndi.agents import make_sac_actor, make_sac_qvalue, make_sac_loss`` builds a whole agent.
"""
from torchrl_ndi.agents.discrete_sac import make_discrete_sac_loss
from torchrl_ndi.agents.lockstep_actor import LockstepActor
from torchrl_ndi.agents.sac import make_sac_loss
from torchrl_ndi.nn import (
    MatmulDtypeChoice,
    ModeActor,
    Standardizer,
    StateActionMLP,
    TanhNormalSampler,
    default_matmul_dtype,
    make_discrete_sac_actor,
    make_discrete_sac_qvalue,
    make_gaussian_exploration_policy,
    make_sac_actor,
    make_sac_qvalue,
    orthogonal_init_,
    parse_matmul_dtype,
)

__all__ = ["make_discrete_sac_actor", "make_discrete_sac_qvalue", "make_discrete_sac_loss", "ModeActor",
           "make_gaussian_exploration_policy", "orthogonal_init_", "MatmulDtypeChoice", "default_matmul_dtype",
           "parse_matmul_dtype", "Standardizer", "StateActionMLP", "make_sac_actor", "make_sac_qvalue", "make_sac_loss",
           "TanhNormalSampler", "LockstepActor"]
