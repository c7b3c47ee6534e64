"""Weight initialisation schemes the baselines' public code uses."""
from __future__ import annotations

import torch
from torch import nn

__all__ = ["orthogonal_init_"]


@torch.no_grad()
def orthogonal_init_(module: nn.Module, *, gain: float = 1.0) -> nn.Module:
    """Orthogonal weights and zero biases for every ``nn.Linear`` in ``module``, in place.

    Keras' ``kernel_initializer='orthogonal'`` with its zero bias, as in ValueDICE's public
    code for both the actor and ``nu`` (Kostrikov et al., 2020). Returns ``module``.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.agents import orthogonal_init_
        >>> layer = orthogonal_init_(torch.nn.Linear(4, 4))
        >>> torch.allclose(layer.weight @ layer.weight.T, torch.eye(4), atol=1e-5)
        True
    """
    layers = [m for m in module.modules() if isinstance(m, nn.Linear)]
    if not layers:
        raise ValueError(f"{type(module).__name__} has no nn.Linear layer to initialise.")
    for layer in layers:
        nn.init.orthogonal_(layer.weight, gain=gain)
        if layer.bias is not None:
            layer.bias.zero_()
    return module
