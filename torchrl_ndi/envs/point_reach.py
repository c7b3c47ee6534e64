"""PointReach: a small continuous-control task with an analytic expert, for fast tests.

A point on a table moves by ``0.05 * action`` per step towards a fixed goal. It gives
the test-suite and the tutorials an imitation task that trains in minutes on a CPU,
with an expert that needs no training, and with early termination (falling off the
table) so the absorbing-state handling is exercised as on Hopper or Walker2d.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from gymnasium import spaces
from tensordict.nn import TensorDictModule
from torch import nn

__all__ = ["PointReachEnv", "PointReachExpert", "make_point_reach_expert", "POINT_REACH_ID"]

POINT_REACH_ID = "torchrl_ndi/PointReach-v0"


class PointReachEnv(gym.Env):
    """A 2-D point that must reach ``goal`` and stay there.

    * Observation: the position, ``[2]``, in ``[-table, table]^2`` while alive.
    * Action: a velocity in ``[-1, 1]^2``; the point moves by ``step_size * action``.
    * Reward: minus the distance to the goal.
    * Start: uniform in a square of half-width ``0.1`` around ``start``.
    * Termination: the point leaves the table (``|x| > table`` in any coordinate).
    * Truncation: after ``max_episode_steps`` (set by the registration, 50).

    Keyword Args:
        goal: goal position. Default ``(0.5, 0.5)``.
        start: centre of the start square. Default ``(-0.5, -0.5)``.
        step_size: distance moved per unit action. Default ``0.05``.
        table: half-width of the table. Default ``1.0``.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        *,
        goal: tuple[float, float] = (0.5, 0.5),
        start: tuple[float, float] = (-0.5, -0.5),
        step_size: float = 0.05,
        table: float = 1.0,
    ) -> None:
        self.goal = np.asarray(goal, dtype=np.float32)
        self.start = np.asarray(start, dtype=np.float32)
        self.step_size = float(step_size)
        self.table = float(table)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(2,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._pos = self.start.copy()

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._pos = (self.start + self.np_random.uniform(-0.1, 0.1, size=2)).astype(np.float32)
        return self._pos.copy(), {}

    def step(self, action):
        action = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)
        self._pos = (self._pos + self.step_size * action).astype(np.float32)
        reward = -float(np.linalg.norm(self._pos - self.goal))
        terminated = bool(np.any(np.abs(self._pos) > self.table))
        return self._pos.copy(), reward, terminated, False, {}


class PointReachExpert(nn.Module):
    """The analytic expert: full speed towards the goal, a proportional stop near it.

    ``action = clip(gain * (goal - position) / step_size, -1, 1)``, plus Gaussian noise of
    std ``noise`` when sampling (TorchRL's exploration type RANDOM), none when
    deterministic. The noise makes demonstrations cover a neighbourhood of the expert's
    path, as a stochastic MuJoCo expert's do.
    """

    def __init__(self, *, goal=(0.5, 0.5), step_size: float = 0.05, gain: float = 0.5, noise: float = 0.1) -> None:
        super().__init__()
        self.register_buffer("goal", torch.as_tensor(goal, dtype=torch.float32))
        self.step_size = float(step_size)
        self.gain = float(gain)
        self.noise = float(noise)

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        from torchrl.envs.utils import ExplorationType, exploration_type

        action = (self.gain * (self.goal - observation) / self.step_size).clamp(-1.0, 1.0)
        if exploration_type() not in (ExplorationType.DETERMINISTIC, ExplorationType.MODE, ExplorationType.MEAN):
            action = (action + self.noise * torch.randn_like(action)).clamp(-1.0, 1.0)
        return action


def make_point_reach_expert(**kwargs) -> TensorDictModule:
    """The PointReach expert as a TorchRL policy module (``observation -> action``)."""
    return TensorDictModule(PointReachExpert(**kwargs), in_keys=["observation"], out_keys=["action"])
