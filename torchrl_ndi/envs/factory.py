"""Building the TorchRL environments of a run."""
from __future__ import annotations

import torch
from torchrl.envs import DoubleToFloat, EnvBase, GymEnv, TransformedEnv

import torchrl_ndi.envs  # noqa: F401  (registers the package's Gymnasium tasks)

__all__ = ["make_env"]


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
