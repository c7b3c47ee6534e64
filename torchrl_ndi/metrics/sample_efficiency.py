"""Environment sample complexity (Table 9): env steps until the return first reaches a level."""
from __future__ import annotations

from collections.abc import Sequence

__all__ = ["evaluations_held", "steps_to_threshold"]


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


def evaluations_held(steps: Sequence[int], returns: Sequence[float], threshold: float) -> tuple[int, int]:
    """How well a run kept a level once it first reached it: ``(held, evaluations)``.

    ``evaluations`` counts the evaluations from the first one at or above ``threshold`` (see
    :func:`steps_to_threshold`) to the last, and ``held`` those among them still at or above it;
    ``(0, 0)`` if the level was never reached. A first crossing alone hides a run that touched the
    level once and fell back (RL curves swing from one evaluation to the next), so state both.

    Examples:
        >>> evaluations_held([1000, 2000, 3000, 4000], [10.0, 95.0, 80.0, 99.0], threshold=90.0)
        (2, 3)
    """
    first = steps_to_threshold(steps, returns, threshold)
    if first is None:
        return 0, 0
    after = [ret for step, ret in zip(steps, returns) if step >= first]
    return sum(ret >= threshold for ret in after), len(after)
