"""Building the TorchRL environments of a run."""
from __future__ import annotations

from collections.abc import Sequence
from functools import partial

import gymnasium as gym
import torch
from torchrl.envs import DoubleToFloat, EnvBase, GymEnv, SerialEnv, TransformedEnv

import torchrl_ndi.envs  # noqa: F401  (registers the package's Gymnasium tasks)

__all__ = ["make_env", "make_lockstep_env"]


def make_env(env_id: str, *, device: torch.device | str = "cpu", seed: int | None = None) -> EnvBase:
    """``GymEnv(env_id)`` with float64 observations cast to float32, on ``device``.

    Gymnasium's MuJoCo tasks return float64 observations; the networks are float32.
    """
    try:
        base = GymEnv(env_id, device=device)
    except Exception as err:  # gymnasium raises several error types for unknown ids
        raise ValueError(
            f"Could not make the Gymnasium env {env_id!r}: {err}. Check the id (e.g. 'Hopper-v5' "
            f"or 'torchrl_ndi/PointReach-v0') and that its dependencies (mujoco) are installed."
        ) from err
    env = TransformedEnv(base, DoubleToFloat())
    if seed is not None:
        env.set_seed(int(seed))
    return env


def make_lockstep_env(env_id: str, *, seeds: Sequence[int], device: torch.device | str = "cpu") -> SerialEnv:
    """``K`` copies of :func:`make_env` ``(env_id)`` stepped as one batched env, copy ``k`` seeded ``seeds[k]``.

    TorchRL's :class:`~torchrl.envs.SerialEnv` (in-process: on a 2-core machine a process per
    copy only adds traffic); its batch dimension is the seed, so a collector's ``[K, n]``
    batches hold seed ``k``'s transitions in row ``k``. Each copy resets on its own when its
    episode ends, from its own seeded RNG, as a single run's env would.

    Raises:
        ValueError: no seeds, or a seed given twice.

    Examples:
        >>> from torchrl_ndi.envs import POINT_REACH_ID, make_lockstep_env
        >>> env = make_lockstep_env(POINT_REACH_ID, seeds=[0, 1, 2])
        >>> env.batch_size, env.reset()["observation"].shape[0]
        (torch.Size([3]), 3)
    """
    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"Lock-step env copies need distinct seeds, at least one; got {seeds}.")
    return SerialEnv(len(seeds), [partial(make_env, env_id, device=device, seed=seed) for seed in seeds],
                     device=device)


def episode_limit(env_id: str, max_episode_steps: int | None = None) -> int:
    """The episode step limit to evaluate ``env_id`` with: ``max_episode_steps`` if given, else the
    limit its Gymnasium registration declares (1000 on the MuJoCo tasks, 50 on PointReach).

    A config that says nothing then evaluates whole episodes: before, forgetting
    ``env.max_episode_steps=1000`` silently evaluated 50-step Hopper episodes (issue 17).

    Raises:
        ValueError: neither is known, or the given limit is not a positive integer.

    Examples:
        >>> from torchrl_ndi.envs import episode_limit
        >>> episode_limit("Hopper-v5"), episode_limit("Hopper-v5", 200)
        (1000, 200)
    """
    if max_episode_steps is not None:
        if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, int) or max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be a positive integer or None, got {max_episode_steps!r}.")
        return max_episode_steps
    try:
        limit = gym.spec(env_id).max_episode_steps
    except Exception as err:  # gymnasium raises several error types for unknown ids
        raise ValueError(f"Unknown Gymnasium env {env_id!r} ({err}); check the id.") from err
    if limit is None:
        raise ValueError(f"{env_id!r} registers no episode limit: set env.max_episode_steps.")
    return int(limit)
