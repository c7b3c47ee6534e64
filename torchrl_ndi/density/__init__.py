"""Density models ``q(s, a)`` of expert state-action pairs (phase 1 of NDI)."""
from torchrl_ndi.density.base import DensityModel
from torchrl_ndi.density.ebm import EnergyModel
from torchrl_ndi.density.made import MADE
from torchrl_ndi.density.serialization import load_density, register_density, save_density

__all__ = ["DensityModel", "MADE", "EnergyModel", "save_density", "load_density", "register_density"]
