"""The common interface of every density model over state-action pairs.

A density model ``q(s, a)`` is fitted to expert state-action pairs in phase 1 of
Neural Density Imitation (Kim et al., "Imitation with Neural Density Models",
NeurIPS 2021) and read as a reward in phase 2. Every model in this package
derives from :class:`DensityModel`, so the reward transforms never depend on
which model is behind them (MADE, an energy-based model, or a user's own flow).
"""
from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator

import torch
from torch import nn

from torchrl_ndi.nn import Standardized

__all__ = ["DensityModel"]


class DensityModel(Standardized, nn.Module):
    """Base class of a density ``q(s, a)`` over concatenated ``(observation, action)``.

    The model works on standardised inputs ``z = (x - loc) / scale`` where
    ``x = cat(observation, action)``; ``loc`` and ``scale`` are buffers computed from
    the demonstrations (:meth:`fit_standardization`) and saved with the model's
    ``state_dict``. :meth:`log_prob` returns the log-density in the *raw* space,
    i.e. it includes the ``-sum(log scale)`` Jacobian term, so a normalised model
    (:attr:`is_normalized`) integrates to one over raw ``(s, a)``.

    Subclasses implement :meth:`log_prob_standardized` and set
    :attr:`is_normalized`.

    Args:
        observation_dim: size of the (flat) observation.
        action_dim: size of the (flat) action.
    """

    #: ``True`` when :meth:`log_prob` is an exact, normalised log-density.
    #: ``False`` for models known only up to an additive constant (EBMs).
    is_normalized: bool = True

    def __init__(self, observation_dim: int, action_dim: int) -> None:
        super().__init__()
        if observation_dim < 1 or action_dim < 0:
            raise ValueError(
                f"observation_dim must be >= 1 and action_dim >= 0, got "
                f"observation_dim={observation_dim}, action_dim={action_dim}."
            )
        self.observation_dim = int(observation_dim)
        self.action_dim = int(action_dim)
        dim = self.observation_dim + self.action_dim
        self.add_standardizer(dim)

    @property
    def input_dim(self) -> int:
        """Size of the concatenated ``(observation, action)`` vector."""
        return self.observation_dim + self.action_dim

    @contextlib.contextmanager
    def scoring(self) -> Iterator[DensityModel]:
        """Evaluation mode without gradients inside the block, the previous mode restored after.

        Scores read in training mode are not repeatable: spectral normalisation runs a step of
        its power iteration, and so changes the weights, on every training-mode forward.

        Examples:
            >>> import torch
            >>> from torchrl_ndi.density import MADE
            >>> m = MADE(2, 1, hidden_sizes=(8,))
            >>> with m.scoring():
            ...     a = m.log_prob(torch.zeros(1, 2), torch.zeros(1, 1))
            ...     b = m.log_prob(torch.zeros(1, 2), torch.zeros(1, 1))
            >>> bool((a == b).all()), m.training
            (True, True)
        """
        was_training = self.training
        self.eval()
        try:
            with torch.no_grad():
                yield self
        finally:
            self.train(was_training)

    def config(self) -> dict:
        """Constructor keyword arguments, saved beside the weights by :func:`save_density`."""
        raise NotImplementedError

    def sharpness_parameters(self) -> list[nn.Parameter]:
        """Parameters that set the model's overall sharpness, fitted at their own learning rate.

        :func:`~torchrl_ndi.training.fit_density` steps them at ``gain_lr`` instead of ``lr``.
        None by default; :class:`~torchrl_ndi.density.EnergyModel` returns its output gain.
        """
        return []

    @torch.no_grad()
    def fit_standardization(
        self, observation: torch.Tensor, action: torch.Tensor, *, min_scale: float = 1e-3
    ) -> None:
        """Sets ``loc`` and ``scale`` to the mean and std of the given pairs.

        Args:
            observation: expert observations, shape ``[N, observation_dim]``.
            action: expert actions, shape ``[N, action_dim]``.
            min_scale: floor of the per-dimension std, so that a constant feature
                (a std of 0) does not make the density infinite. Standardised values
                of such a feature are ``(x - mean) / min_scale``.
        """
        self.standardizer.fit_(self._concat(observation, action), min_scale=min_scale)

    def _concat(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        if not isinstance(observation, torch.Tensor) or not isinstance(action, torch.Tensor):
            raise TypeError(
                "observation and action must be torch.Tensor, got "
                f"{type(observation).__name__} and {type(action).__name__}."
            )
        if observation.shape[-1:] != (self.observation_dim,):
            raise ValueError(
                f"{type(self).__name__} was built for observations of size "
                f"{self.observation_dim}, got a tensor of shape {tuple(observation.shape)}. "
                "Fit a density model on demonstrations of this environment."
            )
        if action.shape[-1:] != (self.action_dim,):
            raise ValueError(
                f"{type(self).__name__} was built for actions of size {self.action_dim}, "
                f"got a tensor of shape {tuple(action.shape)}. "
                "Fit a density model on demonstrations of this environment."
            )
        if observation.shape[:-1] != action.shape[:-1]:
            raise ValueError(
                f"observation and action batch shapes differ: {tuple(observation.shape[:-1])} "
                f"vs {tuple(action.shape[:-1])}."
            )
        if not observation.is_floating_point() or not action.is_floating_point():
            raise TypeError(
                f"observation and action must be floating point, got {observation.dtype} "
                f"and {action.dtype}."
            )
        return torch.cat([observation, action.to(observation.dtype)], dim=-1)

    def standardize(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Returns ``(cat(observation, action) - loc) / scale``."""
        return self.standardizer(self._concat(observation, action))

    def log_prob_standardized(self, z: torch.Tensor) -> torch.Tensor:
        """Log-density of standardised inputs ``z`` (shape ``[..., input_dim]``) -> ``[...]``."""
        raise NotImplementedError

    def log_prob(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Log-density ``log q(s, a)`` of raw pairs.

        Args:
            observation: shape ``[..., observation_dim]``.
            action: shape ``[..., action_dim]``.

        Returns:
            A tensor of shape ``[...]``.
        """
        z = self.standardize(observation, action)
        return self.log_prob_standardized(z) - self.standardizer.log_scale_sum()

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Same as :meth:`log_prob`."""
        return self.log_prob(observation, action)

    def extra_repr(self) -> str:
        return f"observation_dim={self.observation_dim}, action_dim={self.action_dim}"


def gaussian_log_prob(z: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """Element-wise log N(z; mean, exp(log_std)^2)."""
    return -0.5 * ((z - mean) * torch.exp(-log_std)) ** 2 - log_std - 0.5 * math.log(2 * math.pi)
