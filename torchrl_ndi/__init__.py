"""torchrl-ndi: Neural Density Imitation (Kim et al., NeurIPS 2021) as TorchRL components.

The subpackages load on first use (``torchrl_ndi.transforms.ndi_reward`` works after
``import torchrl_ndi``), so importing the package stays cheap.
"""
from __future__ import annotations

import importlib

__version__ = "0.1.0"

_SUBPACKAGES = ("agents", "data", "density", "envs", "experts", "metrics", "nn", "objectives", "sweeps", "training",
                "transforms")
__all__ = ["__version__", *_SUBPACKAGES]


def __getattr__(name: str):
    if name in _SUBPACKAGES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_SUBPACKAGES))
