"""Saving and loading density models (weights, standardisation and constructor config)."""
from __future__ import annotations

import os
from pathlib import Path

import torch

from torchrl_ndi.atomic_io import atomic_torch_save
from torchrl_ndi.density.base import DensityModel
from torchrl_ndi.density.ebm import EnergyModel
from torchrl_ndi.density.made import MADE

__all__ = ["save_density", "load_density", "register_density"]

_REGISTRY: dict[str, type[DensityModel]] = {"MADE": MADE, "EnergyModel": EnergyModel}


def register_density(cls: type[DensityModel]) -> type[DensityModel]:
    """Registers a user density class so :func:`load_density` can rebuild it (usable as a decorator)."""
    if not (isinstance(cls, type) and issubclass(cls, DensityModel)):
        raise TypeError(f"register_density expects a DensityModel subclass, got {cls!r}.")
    _REGISTRY[cls.__name__] = cls
    return cls


def save_density(model: DensityModel, path: str | os.PathLike) -> Path:
    """Atomically writes the model's class name, config and ``state_dict`` (incl. standardisation)."""
    if type(model).__name__ not in _REGISTRY:
        raise ValueError(
            f"{type(model).__name__} is not registered; decorate it with "
            "torchrl_ndi.density.register_density so that it can be loaded back."
        )
    payload = {
        "class": type(model).__name__,
        "config": model.config(),
        "state_dict": {k: v.detach().cpu() for k, v in model.state_dict().items()},
    }
    return atomic_torch_save(payload, path)


def load_density(path: str | os.PathLike, *, map_location: str | torch.device = "cpu") -> DensityModel:
    """Rebuilds a model saved by :func:`save_density` (``weights_only`` loading, no pickle).

    The model comes back in evaluation mode, ready to score: in training mode every forward
    would move its spectral normalisation's power iteration, so that the same pairs scored
    twice would differ. Call ``.train()`` on it to fit it further.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"No density model file at {path}.")
    try:
        payload = torch.load(path, map_location=map_location, weights_only=True)
    except Exception as err:  # truncated or foreign file
        raise ValueError(f"{path} is not a readable density model file ({err}).") from err
    if not isinstance(payload, dict) or {"class", "config", "state_dict"} - payload.keys():
        raise ValueError(f"{path} is not a density model file written by save_density.")
    cls = _REGISTRY.get(payload["class"])
    if cls is None:
        raise ValueError(
            f"{path} holds a {payload['class']!r} model, which is not registered "
            f"(known: {sorted(_REGISTRY)}); call register_density on its class first."
        )
    config = dict(payload["config"])
    if "hidden_sizes" in config:
        config["hidden_sizes"] = tuple(config["hidden_sizes"])
    model = cls(**config)
    model.load_state_dict(payload["state_dict"])
    return model.to(map_location).eval()
