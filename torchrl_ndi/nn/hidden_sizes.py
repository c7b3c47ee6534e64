"""Validation of MLP widths, shared by every network of the package."""
from __future__ import annotations

__all__ = ["check_hidden_sizes"]


def check_hidden_sizes(hidden_sizes) -> tuple[int, ...]:
    """Validates MLP widths: a non-empty sequence of positive ints."""
    sizes = tuple(int(h) for h in hidden_sizes)
    if not sizes or any(h < 1 for h in sizes):
        raise ValueError(f"hidden_sizes must be a non-empty sequence of positive ints, got {tuple(hidden_sizes)}.")
    return sizes
