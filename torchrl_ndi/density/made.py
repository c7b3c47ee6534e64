"""MADE: a masked autoregressive density over standardised ``(s, a)`` pairs.

Germain et al., "MADE: Masked Autoencoder for Distribution Estimation", ICML 2015;
used as the density model of NDI+MADE in Kim et al., "Imitation with Neural Density
Models", NeurIPS 2021.
"""
from __future__ import annotations


import torch
from torch import nn

from torchrl_ndi.density.base import DensityModel, gaussian_log_prob
from torchrl_ndi.nn.hidden_sizes import check_hidden_sizes
from torchrl_ndi.density.layers import GainLinear, MaskedLinear, maybe_spectral_norm

__all__ = ["MADE"]

_LOG_STD_BOUND = 7.0


class MADE(DensityModel):
    """Masked autoregressive density with Gaussian or mixture-of-Gaussian conditionals.

    ``log q(x) = sum_d log p(z_d | z_<d)`` on standardised ``z``; each conditional is a
    mixture of ``num_components`` Gaussians whose parameters come from one masked MLP
    (inputs in their natural order: observation dimensions first, then action
    dimensions). The log-density is exact and normalised (:attr:`is_normalized`).

    Defaults follow the paper's appendix B: two hidden layers of 256 tanh units with
    spectral normalisation on every layer. The output layer carries a learned per-unit
    gain (see :class:`~torchrl_ndi.density.layers.GainLinear`) so that spectral
    normalisation does not cap how narrow a conditional can be.

    Args:
        observation_dim: size of the observation.
        action_dim: size of the action.

    Keyword Args:
        hidden_sizes: widths of the hidden layers. Default ``(256, 256)``.
        num_components: Gaussians per conditional; ``1`` is a Gaussian MADE. Default ``1``.
        spectral_norm: spectral normalisation on every layer. Default ``True``.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.density import MADE
        >>> made = MADE(3, 2, hidden_sizes=(32, 32))
        >>> made.log_prob(torch.randn(5, 3), torch.randn(5, 2)).shape
        torch.Size([5])
    """

    is_normalized = True

    def __init__(
        self,
        observation_dim: int,
        action_dim: int,
        *,
        hidden_sizes: tuple[int, ...] = (256, 256),
        num_components: int = 1,
        spectral_norm: bool = True,
    ) -> None:
        super().__init__(observation_dim, action_dim)
        if num_components < 1:
            raise ValueError(f"num_components must be >= 1, got {num_components}.")
        self.hidden_sizes = check_hidden_sizes(hidden_sizes)
        self.num_components = int(num_components)
        self.spectral_norm = bool(spectral_norm)
        dim = self.input_dim
        self._params_per_dim = 2 * self.num_components + (self.num_components if self.num_components > 1 else 0)

        degrees = [torch.arange(1, dim + 1)]
        for h in self.hidden_sizes:
            # hidden degrees cycle over 1..dim-1 (deterministic: no seed-dependent masks)
            degrees.append(torch.arange(h) % max(dim - 1, 1) + 1)
        layers: list[nn.Module] = []
        prev = dim
        for d_prev, d_cur, h in zip(degrees[:-1], degrees[1:], self.hidden_sizes):
            mask = (d_cur[:, None] >= d_prev[None, :]).float()
            layers.append(maybe_spectral_norm(MaskedLinear(prev, h, mask), self.spectral_norm))
            layers.append(nn.Tanh())
            prev = h
        out_degrees = torch.arange(1, dim + 1).repeat(self._params_per_dim)
        out_mask = (out_degrees[:, None] > degrees[-1][None, :]).float()
        n_out = dim * self._params_per_dim
        out_layer = maybe_spectral_norm(MaskedLinear(prev, n_out, out_mask), self.spectral_norm)
        layers.append(GainLinear(out_layer, n_out) if self.spectral_norm else out_layer)
        self.net = nn.Sequential(*layers)

    def config(self) -> dict:
        return {
            "observation_dim": self.observation_dim,
            "action_dim": self.action_dim,
            "hidden_sizes": list(self.hidden_sizes),
            "num_components": self.num_components,
            "spectral_norm": self.spectral_norm,
        }

    def conditionals(self, z: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Parameters of ``p(z_d | z_<d)`` for every ``d``.

        Returns:
            ``(mean, log_std, log_weight)``, each of shape ``[..., input_dim, num_components]``;
            ``log_weight`` is normalised over components.
        """
        out = self.net(z)
        out = out.unflatten(-1, (self._params_per_dim, self.input_dim)).transpose(-1, -2)
        k = self.num_components
        mean = out[..., :k]
        log_std = _LOG_STD_BOUND * torch.tanh(out[..., k : 2 * k] / _LOG_STD_BOUND)
        if k > 1:
            log_weight = torch.log_softmax(out[..., 2 * k :], dim=-1)
        else:
            log_weight = torch.zeros_like(mean)
        return mean, log_std, log_weight

    def log_prob_standardized(self, z: torch.Tensor) -> torch.Tensor:
        mean, log_std, log_weight = self.conditionals(z)
        per_component = gaussian_log_prob(z.unsqueeze(-1), mean, log_std) + log_weight
        return torch.logsumexp(per_component, dim=-1).sum(-1)

    @torch.no_grad()
    def sample(self, n: int, *, generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """Draws ``n`` raw ``(observation, action)`` pairs, one dimension at a time."""
        z = torch.zeros(n, self.input_dim, device=self.loc.device, dtype=self.loc.dtype)
        for d in range(self.input_dim):
            mean, log_std, log_weight = self.conditionals(z)
            comp = torch.multinomial(log_weight[:, d].exp(), 1, generator=generator).squeeze(-1)
            rows = torch.arange(n, device=z.device)
            eps = torch.randn(n, device=z.device, dtype=z.dtype, generator=generator)
            z[:, d] = mean[rows, d, comp] + log_std[rows, d, comp].exp() * eps
        x = z * self.scale + self.loc
        return x[:, : self.observation_dim], x[:, self.observation_dim :]

    def extra_repr(self) -> str:
        return (
            f"{super().extra_repr()}, hidden_sizes={self.hidden_sizes}, "
            f"num_components={self.num_components}, spectral_norm={self.spectral_norm}"
        )


