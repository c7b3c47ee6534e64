"""Policy and critic factories shared by NDI and the baselines."""
from torchrl_ndi.agents.sac import make_sac_actor, make_sac_loss, make_sac_qvalue
from torchrl_ndi.agents.standardizer import Standardizer

__all__ = ["Standardizer", "make_sac_actor", "make_sac_qvalue", "make_sac_loss"]
