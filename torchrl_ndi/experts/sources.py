"""Where a run's expert demonstrations come from: a file, or a built-in expert."""
from __future__ import annotations

import os

from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType

from torchrl_ndi.data.collection import collect_demonstrations
from torchrl_ndi.data.demonstrations import load_demonstrations, select_trajectories
from torchrl_ndi.envs.factory import make_env
from torchrl_ndi.envs.point_reach import POINT_REACH_ID, make_point_reach_expert
from torchrl_ndi.experts.store import available_experts, load_shipped_demonstrations

__all__ = ["expert_demonstrations", "BUILT_IN_EXPERT_SEED"]

#: Seed of the env when recording demonstrations from a built-in (analytic) expert, so
#: every run and test sees the same demonstration pool.
BUILT_IN_EXPERT_SEED = 12345


def expert_demonstrations(
    env_id: str,
    *,
    num_trajectories: int,
    seed: int,
    path: str | os.PathLike | None = None,
    pool_size: int = 25,
) -> TensorDict:
    """Returns ``num_trajectories`` expert demonstrations for ``env_id``, sub-sampled by ``seed``.

    With ``path``, they are read from a file written by
    :func:`~torchrl_ndi.data.save_demonstrations`. Without it, a task with a shipped expert
    (:func:`~torchrl_ndi.experts.available_experts`) uses its checksum-verified
    demonstrations; a task with a built-in analytic expert (PointReach) records a pool of
    ``pool_size`` trajectories with a fixed seed (:data:`BUILT_IN_EXPERT_SEED`) first.

    Raises:
        ValueError: no file was given and the task has no built-in expert.
    """
    if path is not None:
        data, metadata = load_demonstrations(path)
        recorded_on = metadata.get("env_id")
        if recorded_on is not None and recorded_on != env_id:
            raise ValueError(f"{path} holds demonstrations of {recorded_on!r}, not of {env_id!r}.")
    elif env_id in available_experts():
        return load_shipped_demonstrations(env_id, num_trajectories=num_trajectories, seed=seed)
    elif env_id == POINT_REACH_ID:
        env = make_env(env_id)
        data = collect_demonstrations(
            env,
            make_point_reach_expert(),
            num_trajectories=pool_size,
            max_steps=50,
            seed=BUILT_IN_EXPERT_SEED,
            exploration_type=ExplorationType.RANDOM,
        )
    else:
        raise ValueError(
            f"There are no built-in demonstrations for {env_id!r}; pass the path of a file written "
            "by torchrl_ndi.data.save_demonstrations (demonstrations.path=... in the examples)."
        )
    return select_trajectories(data, num_trajectories, seed=seed)


