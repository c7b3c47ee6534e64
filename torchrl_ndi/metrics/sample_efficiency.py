"""Environment sample complexity (Table 9): env steps until the return first reaches a level."""
from __future__ import annotations

from collections.abc import Sequence

__all__ = ["steps_to_threshold"]


def steps_to_threshold(steps: Sequence[int], returns: Sequence[float], threshold: float) -> int | None:
    """The first evaluation step whose return is ``>= threshold``; ``None`` if never reached.

    With ``threshold = fraction * expert_return`` this is Table 9's "steps to expert level"
    (state the fraction with the number).

    Examples:
        >>> steps_to_threshold([1000, 2000, 3000], [10.0, 95.0, 99.0], threshold=90.0)
        2000
    """
    if len(steps) != len(returns):
        raise ValueError(f"steps and returns differ in length: {len(steps)} vs {len(returns)}.")
    if list(steps) != sorted(steps):
        raise ValueError("steps must be increasing (evaluation order).")
    for step, ret in zip(steps, returns):
        if ret >= threshold:
            return int(step)
    return None
