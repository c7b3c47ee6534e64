"""The gradient penalty on per-sample interpolates, shared by GAIL's discriminator and ValueDICE's nu."""
from __future__ import annotations

from collections.abc import Callable, Sequence

import torch

__all__ = ["interpolated_gradient_penalty"]


def interpolated_gradient_penalty(
    fn: Callable[..., torch.Tensor],
    inputs_a: Sequence[torch.Tensor],
    inputs_b: Sequence[torch.Tensor],
    *,
    eps: float = 0.0,
    input_scale: torch.Tensor | None = None,
) -> torch.Tensor:
    """``E[(||grad_x fn(x_hat)|| - 1)^2]`` with ``x_hat = u x_a + (1 - u) x_b``, ``u ~ U(0, 1)`` per sample.

    The penalty of WGAN-GP (Gulrajani et al., 2017), as GAIL/DAC and ValueDICE use it on
    ``(observation, action)`` pairs. One ``u`` is drawn per *sample* (row), shared by all of
    its inputs, so ``x_hat`` lies on the segment between two real pairs; the norm is taken
    over all inputs of a sample together. The interpolates are detached from ``inputs_a``
    and ``inputs_b``: only ``fn``'s parameters get the penalty's gradient.

    Args:
        fn: maps the inputs (in the order given) to one value per sample, ``[N, 1]`` or ``[N]``.
        inputs_a: tensors of shape ``[N, d_i]``, e.g. ``(expert_obs, expert_action)``.
        inputs_b: tensors of the same shapes, e.g. ``(policy_obs, policy_action)``.

    Keyword Args:
        eps: added to the gradient before its norm (ValueDICE's public code adds float32's
            machine epsilon so the norm's gradient is defined at zero). Default ``0``.
        input_scale: per-feature scale of the concatenated inputs; the gradient is multiplied
            by it, which gives the gradient with respect to the standardised input
            ``(x - loc) / input_scale`` of a network that standardises internally (such as
            :class:`~torchrl_ndi.agents.StateActionMLP`). ``None``: raw inputs.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.objectives import interpolated_gradient_penalty
        >>> w = torch.tensor([3.0, 4.0])  # a linear fn: gradient norm 5 everywhere
        >>> interpolated_gradient_penalty(lambda x: x @ w, [torch.randn(8, 2)], [torch.randn(8, 2)])
        tensor(16.)
    """
    if len(inputs_a) != len(inputs_b) or not inputs_a:
        raise ValueError(f"inputs_a and inputs_b must be non-empty and of equal length, got {len(inputs_a)} "
                         f"and {len(inputs_b)} tensors.")
    n = inputs_a[0].shape[0]
    for x, y in zip(inputs_a, inputs_b):
        if x.shape != y.shape or x.shape[0] != n:
            raise ValueError(f"Interpolated inputs must share one shape per pair and one batch size, got "
                             f"{[tuple(t.shape) for t in inputs_a]} and {[tuple(t.shape) for t in inputs_b]}; "
                             "sample the two batches with the same batch size.")
    u = torch.rand(n, 1, device=inputs_a[0].device, dtype=inputs_a[0].dtype)
    mixed = [(u * x + (1 - u) * y).detach().requires_grad_(True) for x, y in zip(inputs_a, inputs_b)]
    grads = torch.autograd.grad(fn(*mixed).sum(), mixed, create_graph=True)
    grad = torch.cat(grads, dim=-1)
    if input_scale is not None:
        if input_scale.shape != grad.shape[-1:]:
            raise ValueError(f"input_scale must have one entry per input feature ({grad.shape[-1]}), got shape "
                             f"{tuple(input_scale.shape)}.")
        grad = grad * input_scale
    norm = (grad + eps).norm(dim=-1)
    return ((norm - 1) ** 2).mean()
