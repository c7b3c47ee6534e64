"""Network building blocks with no dependency on the rest of the package (the bottom layer)."""
from torchrl_ndi.nn.standardizer import Standardizer, legacy_standardizer_keys

__all__ = ["Standardizer", "legacy_standardizer_keys"]
