"""Task performance: the normalised score ``(R - R_random) / (R_expert - R_random)``."""
from __future__ import annotations

import torch

__all__ = ["normalized_score"]


def normalized_score(returns, *, random_return: float, expert_return: float) -> torch.Tensor:
    """``(R - R_random) / (R_expert - R_random)``: 0 is the random policy, 1 the expert.

    Use the expert manifest's ``random_return_mean`` and ``expert_return_mean`` so every
    method is scored against the same two ends (the paper's v2-era returns do not compare
    with Gymnasium v5's; normalised scores do).

    Examples:
        >>> normalized_score([14.0, 1790.5, 3567.0], random_return=14.0, expert_return=3567.0)
        tensor([0.0000, 0.5000, 1.0000])
    """
    if not expert_return > random_return:
        raise ValueError(
            f"expert_return ({expert_return}) must exceed random_return ({random_return}) for a normalised score."
        )
    r = torch.as_tensor(returns, dtype=torch.float32)
    return (r - random_return) / (expert_return - random_return)
