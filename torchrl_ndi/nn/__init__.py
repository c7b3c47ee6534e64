"""Network building blocks with no dependency on the rest of the package (the bottom layer)."""
from torchrl_ndi.nn.standardizer import Standardized, Standardizer, legacy_standardizer_keys

__all__ = ["Standardized", "Standardizer", "legacy_standardizer_keys"]
