"""Expert state-action pairs with Gaussian noise in units of the expert's own spread."""
from __future__ import annotations

import torch

__all__ = ["perturb_pairs"]


def perturb_pairs(
    observation: torch.Tensor,
    action: torch.Tensor,
    noise: float,
    *,
    generator: torch.Generator,
    action_low: torch.Tensor | None = None,
    action_high: torch.Tensor | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """``(s + noise * std_s * eps, a + noise * std_a * eps')`` with the pairs' per-dimension stds.

    The reference "near the expert, but off it" that the density reward's checks and its
    perturbed absorbing value use (Neural Density Imitation, Kim et al., NeurIPS 2021, reads
    a reward off such pairs). The observation noise is drawn first, then the action noise, from
    ``generator``; actions are clipped to ``[action_low, action_high]`` when given.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.data import perturb_pairs
        >>> o, a = torch.randn(100, 3), torch.rand(100, 2) * 2 - 1
        >>> po, pa = perturb_pairs(o, a, 0.5, generator=torch.Generator().manual_seed(0),
        ...                        action_low=-torch.ones(2), action_high=torch.ones(2))
        >>> po.shape, bool((pa.abs() <= 1).all())
        (torch.Size([100, 3]), True)
    """
    if not noise > 0:
        raise ValueError(f"noise must be > 0 (in expert standard deviations), got {noise}.")
    noisy_o = observation + noise * observation.std(0) * torch.randn(
        observation.shape, generator=generator, device=observation.device)
    noisy_a = action + noise * action.std(0) * torch.randn(action.shape, generator=generator, device=action.device)
    if action_low is not None and action_high is not None:
        noisy_a = torch.maximum(torch.minimum(noisy_a, action_high), action_low)
    return noisy_o, noisy_a
