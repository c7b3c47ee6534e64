"""An MLP on standardised, concatenated ``(observation, action)``: GAIL's discriminator, RED's networks, ValueDICE's nu."""
from __future__ import annotations

import torch
from torch import nn

from torchrl_ndi.nn.matmul_dtype import MatmulDtypeChoice
from torchrl_ndi.nn.hidden_sizes import check_hidden_sizes
from torchrl_ndi.nn.standardizer import Standardized

__all__ = ["StateActionMLP"]


class StateActionMLP(Standardized, nn.Module):
    """``MLP(standardise(cat(observation, action))) -> [..., out_features]``.

    The baselines' networks (Kim et al., NeurIPS 2021, appendix B: two layers of 256):
    the GAIL discriminator (``out_features=1``, a logit) and RED's random target and
    trained predictor (``out_features = k``).

    Args:
        observation_dim: size of the observation.
        action_dim: size of the action.

    Keyword Args:
        out_features: output size. Default ``1``.
        hidden_sizes: hidden widths. Default ``(256, 256)``.
        activation: activation class. Default ``nn.ReLU``.
        output_bias: whether the last layer has a bias. Default ``True`` (ValueDICE's ``nu``
            has none).
        matmul_dtype: dtype of the input and hidden layers' matmuls: ``"float32"`` (default,
            plain ``nn.Linear``), ``"bfloat16"``, or ``"auto"`` (bfloat16 where the parameters'
            device multiplies it natively, see
            :func:`~torchrl_ndi.agents.default_matmul_dtype`). Parameters, standardisation and
            the output layer stay float32 (the output is float32 in every mode), as in
            :class:`~torchrl_ndi.objectives.FusedSACLoss`: a bfloat16 output would round
            ``nu(s, a) - gamma nu(s', a')`` or a logit to 3 significant digits. What bfloat16
            buys depends on the CPU (measured on the :doc:`/performance` page); it is opt-in
            because its effect on learning has not been measured yet.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.agents import StateActionMLP
        >>> d = StateActionMLP(3, 2, hidden_sizes=(16,))
        >>> d(torch.randn(4, 3), torch.randn(4, 2)).shape
        torch.Size([4, 1])
    """

    def __init__(
        self,
        observation_dim: int,
        action_dim: int,
        *,
        out_features: int = 1,
        hidden_sizes: tuple[int, ...] = (256, 256),
        activation: type[nn.Module] = nn.ReLU,
        output_bias: bool = True,
        matmul_dtype: torch.dtype | str = "float32",
    ) -> None:
        super().__init__()
        self._matmul_dtype = MatmulDtypeChoice(matmul_dtype)
        self.observation_dim, self.action_dim = int(observation_dim), int(action_dim)
        self.out_features = int(out_features)
        layers: list[nn.Module] = []
        prev = self.observation_dim + self.action_dim
        for h in check_hidden_sizes(hidden_sizes):
            layers += [nn.Linear(prev, h), activation()]
            prev = h
        layers.append(nn.Linear(prev, self.out_features, bias=output_bias))
        self.net = nn.Sequential(*layers)
        self.add_standardizer(self.observation_dim + self.action_dim)

    @torch.no_grad()
    def fit_standardization(
        self, observation: torch.Tensor, action: torch.Tensor, *, min_scale: float = 1e-3,
        standardize_action: bool = True,
    ) -> None:
        """Standardise inputs with the mean and std of the given (expert) pairs.

        ``standardize_action=False`` leaves the (already bounded) actions as they are, as
        ValueDICE's public code does.
        """
        self.standardizer.fit_(self._concat(observation, action), min_scale=min_scale,
                               keep=None if standardize_action else slice(self.observation_dim, None))

    def _concat(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        if observation.shape[-1] != self.observation_dim or action.shape[-1] != self.action_dim:
            raise ValueError(
                f"{type(self).__name__} expects observations of size {self.observation_dim} and actions of "
                f"size {self.action_dim}, got shapes {tuple(observation.shape)} and {tuple(action.shape)}."
            )
        return torch.cat([observation, action], dim=-1)

    @property
    def matmul_dtype(self) -> torch.dtype:
        """The dtype the input and hidden layers multiply in (``"auto"`` resolved on the parameters' device)."""
        return self._matmul_dtype.on(self.loc.device)

    def forward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        x = self.standardizer(self._concat(observation, action))
        dtype = self.matmul_dtype
        if dtype == torch.float32:
            return self.net(x)
        *hidden, output = self.net
        for layer in hidden:
            if isinstance(layer, nn.Linear):
                bias = None if layer.bias is None else layer.bias.to(dtype)
                x = nn.functional.linear(x.to(dtype), layer.weight.to(dtype), bias)
            else:
                x = layer(x)
        return output(x.float())
