"""GAIL's stopping rule: stop when the per-episode discriminator reward has saturated."""
from __future__ import annotations

from collections import deque

import torch

__all__ = ["SaturationStopper"]


class SaturationStopper:
    """Signals a stop when the mean reward of the last ``window`` episodes stops improving.

    The rule of the paper's GAIL runs (Kim et al., NeurIPS 2021, appendix B: "stop training
    when this reward saturates over 40 episodes"), made precise: after each finished
    training episode, the mean of its per-step discriminator reward is recorded; once
    ``window`` episodes have passed since the best ``window``-episode average was set
    without that average improving by more than ``tolerance`` (relative), :attr:`saturated`
    becomes ``True``.

    Episodes are accumulated from collected batches, so they may span several batches.

    Keyword Args:
        window: episodes per average and patience. Default ``40``.
        tolerance: relative improvement that counts. Default ``0.01``.

    Examples:
        >>> s = SaturationStopper(window=2, tolerance=0.0)
        >>> for r in [1.0, 2.0, 3.0, 3.0, 3.0, 3.0, 3.0]:
        ...     s.add_episode(r)
        >>> s.saturated
        True
    """

    def __init__(self, *, window: int = 40, tolerance: float = 0.01) -> None:
        if window < 1:
            raise ValueError(f"window must be >= 1, got {window}.")
        self.window, self.tolerance = int(window), float(tolerance)
        self._recent: deque[float] = deque(maxlen=self.window)
        self._best = -float("inf")
        self._since_best = 0
        self._sum, self._count = 0.0, 0
        self.saturated = False

    def add_episode(self, mean_reward: float) -> None:
        """Records one finished episode's mean per-step reward."""
        self._recent.append(float(mean_reward))
        if len(self._recent) < self.window:
            return
        average = sum(self._recent) / self.window
        if average > self._best + self.tolerance * abs(self._best if self._best > -float("inf") else 0.0):
            self._best, self._since_best = average, 0
        else:
            self._since_best += 1
            if self._since_best >= self.window:
                self.saturated = True

    def add_transitions(self, rewards: torch.Tensor, done: torch.Tensor) -> None:
        """Accumulates a collected batch's rewards ``[T, 1]``; an episode ends where ``done``."""
        for r, d in zip(rewards.reshape(-1).tolist(), done.reshape(-1).tolist()):
            self._sum += r
            self._count += 1
            if d:
                self.add_episode(self._sum / self._count)
                self._sum, self._count = 0.0, 0

    def state_dict(self) -> dict:
        return {"recent": torch.tensor(list(self._recent)), "best": torch.tensor(self._best),
                "since_best": self._since_best, "saturated": self.saturated,
                "partial": torch.tensor([self._sum, float(self._count)])}

    def load_state_dict(self, state: dict) -> None:
        self._recent = deque(state["recent"].tolist(), maxlen=self.window)
        self._best = float(state["best"])
        self._since_best = int(state["since_best"])
        self.saturated = bool(state["saturated"])
        self._sum, count = state["partial"].tolist()
        self._count = int(count)
