"""Feature standardisation ``(x - loc) / scale`` as a module, shared by every network that standardises."""
from __future__ import annotations

import torch
from torch import nn

__all__ = ["Standardized", "Standardizer", "legacy_standardizer_keys"]


class Standardizer(nn.Module):
    """``(x - loc) / scale`` with ``loc`` and ``scale`` saved as buffers.

    The one standardisation of the package: the actor's observations
    (:func:`~torchrl_ndi.agents.make_sac_actor`; the appendix of Kim et al., NeurIPS 2021,
    reports that standardising observations "drastically" improves behavioural cloning), the
    density models' state-action pairs, the MI critics' states and the baselines' state-action
    networks each hold one, fitted on the expert's data.

    Args:
        loc: per-feature mean.
        scale: per-feature std (floored at ``min_scale``).
        min_scale: floor of ``scale``, so that a constant feature (a std of 0) does not divide by
            zero; its standardised values are ``(x - mean) / min_scale``. Default ``1e-3``.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.nn import Standardizer
        >>> s = Standardizer.identity(2).fit_(torch.tensor([[0.0, 1.0], [2.0, 1.0]]))
        >>> s.loc, s.scale
        (tensor([1., 1.]), tensor([1.4142e+00, 1.0000e-03]))
        >>> s(torch.tensor([[3.0, 1.0]]))
        tensor([[1.4142, 0.0000]])
    """

    def __init__(self, loc: torch.Tensor, scale: torch.Tensor, *, min_scale: float = 1e-3) -> None:
        super().__init__()
        if loc.shape != scale.shape or loc.ndim != 1:
            raise ValueError(f"loc and scale must be 1-D of equal shape, got {tuple(loc.shape)} and {tuple(scale.shape)}.")
        self.min_scale = float(min_scale)
        self.register_buffer("loc", loc.detach().clone().float())
        self.register_buffer("scale", scale.detach().clone().float().clamp_min(min_scale))

    @classmethod
    def identity(cls, dim: int, **kwargs) -> Standardizer:
        """The identity on ``dim`` features (``loc = 0``, ``scale = 1``), to be fitted later."""
        return cls(torch.zeros(dim), torch.ones(dim), **kwargs)

    @classmethod
    def from_data(cls, x: torch.Tensor, **kwargs) -> Standardizer:
        """Statistics of ``x`` (shape ``[N, D]``)."""
        if x.ndim != 2 or x.shape[0] < 2:
            raise ValueError(f"Standardizer.from_data needs a [N >= 2, D] tensor, got {tuple(x.shape)}.")
        return cls(x.mean(0), x.std(0), **kwargs)

    @property
    def dim(self) -> int:
        return self.loc.shape[0]

    @torch.no_grad()
    def fit_(self, x: torch.Tensor, *, min_scale: float | None = None, keep: slice | None = None) -> Standardizer:
        """Sets ``loc`` and ``scale`` in place to the mean and std of ``x`` (``[N >= 2, dim]``).

        Args:
            x: the data.
            min_scale: floor of the std; default: the constructor's.
            keep: features left as they are (``loc = 0``, ``scale = 1``), e.g. already bounded
                actions.

        Returns:
            ``self``.
        """
        x = x.reshape(-1, x.shape[-1]) if x.ndim > 2 else x
        if x.ndim != 2 or x.shape[-1] != self.dim:
            raise ValueError(f"Standardizer of {self.dim} features fitted on a tensor of shape {tuple(x.shape)}.")
        if x.shape[0] < 2:
            raise ValueError(f"Standardisation needs at least 2 samples, got {x.shape[0]}.")
        loc = x.mean(0)
        scale = x.std(0).clamp_min(self.min_scale if min_scale is None else min_scale)
        if keep is not None:
            loc[keep], scale[keep] = 0.0, 1.0
        self.loc.copy_(loc)
        self.scale.copy_(scale)
        return self

    def log_scale_sum(self) -> torch.Tensor:
        """``sum(log scale)``: the log-Jacobian that a density on standardised inputs subtracts."""
        return self.scale.log().sum()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.loc) / self.scale


def legacy_standardizer_keys(module: nn.Module, attribute: str = "standardizer") -> None:
    """Lets ``module`` load state dicts saved before its standardisation became a :class:`Standardizer`.

    Those hold ``<prefix>loc`` and ``<prefix>scale``; they are renamed to
    ``<prefix><attribute>.loc`` and ``.scale`` on load, so older run folders and files still load.
    """

    def hook(state_dict, prefix, *args, **kwargs):
        for name in ("loc", "scale"):
            old, new = f"{prefix}{name}", f"{prefix}{attribute}.{name}"
            if old in state_dict and new not in state_dict:
                state_dict[new] = state_dict.pop(old)

    module._register_load_state_dict_pre_hook(hook)


class Standardized:
    """Mixin of a module whose inputs go through a :class:`Standardizer` at ``self.standardizer``.

    :meth:`add_standardizer` creates it (the identity, to be fitted) and lets state dicts of the
    older layout load (:func:`legacy_standardizer_keys`); :attr:`loc` and :attr:`scale` read it.
    """

    def add_standardizer(self, dim: int) -> None:
        self.standardizer = Standardizer.identity(dim)
        legacy_standardizer_keys(self)

    @property
    def loc(self) -> torch.Tensor:
        """The standardisation's mean (of :attr:`standardizer`)."""
        return self.standardizer.loc

    @property
    def scale(self) -> torch.Tensor:
        """The standardisation's std (of :attr:`standardizer`)."""
        return self.standardizer.scale
