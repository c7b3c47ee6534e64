"""Where a run's expert demonstrations come from: a file, or a built-in expert."""
from __future__ import annotations

import os

from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType

from torchrl_ndi.data.collection import collect_demonstrations
from torchrl_ndi.data.demonstrations import drop_first_steps, load_demonstrations, select_trajectories
from torchrl_ndi.data.minari_format import load_minari_demonstrations
from torchrl_ndi.envs.factory import make_env
from torchrl_ndi.envs.point_reach import POINT_REACH_ID, make_point_reach_expert
from torchrl_ndi.experts.store import available_experts, load_shipped_demonstrations

__all__ = ["expert_demonstrations", "BUILT_IN_EXPERT_SEED", "DEMONSTRATION_SOURCES"]

#: The values of ``source`` in :func:`expert_demonstrations` (``demonstrations.source`` in the examples).
DEMONSTRATION_SOURCES = ("auto", "file", "expert", "minari")

#: Seed of the env when recording demonstrations from a built-in (analytic) expert, so
#: every run and test sees the same demonstration pool.
BUILT_IN_EXPERT_SEED = 12345


def expert_demonstrations(
    env_id: str,
    *,
    num_trajectories: int,
    seed: int,
    source: str = "auto",
    path: str | os.PathLike | None = None,
    dataset_id: str | None = None,
    reader: str = "auto",
    pool_size: int = 25,
    skip_first_steps: int | None = None,
) -> TensorDict:
    """Returns ``num_trajectories`` expert demonstrations for ``env_id``, sub-sampled by ``seed``.

    Sources (``source``):

    * ``"file"``: ``path``, a file written by :func:`~torchrl_ndi.data.save_demonstrations`.
    * ``"minari"``: the local Minari dataset ``dataset_id`` under ``path`` (Minari's datasets
      folder when ``path`` is ``None``), read by :func:`~torchrl_ndi.data.load_minari_demonstrations`
      with ``reader``; one episode is one trajectory. Nothing is downloaded.
    * ``"expert"``: the task's own expert. A task with a shipped expert
      (:func:`~torchrl_ndi.experts.available_experts`) uses its checksum-verified
      demonstrations; a task with a built-in analytic expert (PointReach) records a pool of
      ``pool_size`` trajectories with a fixed seed (:data:`BUILT_IN_EXPERT_SEED`) first.
    * ``"auto"`` (default): ``"minari"`` when ``dataset_id`` is given, else ``"file"`` when
      ``path`` is, else ``"expert"``.

    A file or dataset that records the env it was made on must have been made on ``env_id``.
    ``skip_first_steps`` drops each chosen trajectory's first steps
    (:func:`~torchrl_ndi.data.drop_first_steps`); ``None`` or ``0`` (default) keeps the demonstrations
    as recorded, the paper's protocol.

    Raises:
        ValueError: an unknown source, a missing ``path`` or ``dataset_id``, data of another
            env, or no expert for the task.

    Examples:
        >>> from torchrl_ndi.experts import expert_demonstrations
        >>> demos = expert_demonstrations("torchrl_ndi/PointReach-v0", num_trajectories=2, seed=0)
        >>> demos["trajectory"].unique().numel(), demos["observation"].shape[-1]
        (2, 2)
    """
    if source not in DEMONSTRATION_SOURCES:
        raise ValueError(f"source must be one of {DEMONSTRATION_SOURCES}, got {source!r}.")
    data = _chosen_demonstrations(env_id, num_trajectories=num_trajectories, seed=seed, source=source, path=path,
                                  dataset_id=dataset_id, reader=reader, pool_size=pool_size)
    return drop_first_steps(data, skip_first_steps or 0)


def _chosen_demonstrations(env_id: str, *, num_trajectories: int, seed: int, source: str,
                           path: str | os.PathLike | None, dataset_id: str | None, reader: str,
                           pool_size: int) -> TensorDict:
    """The ``num_trajectories`` demonstrations of :func:`expert_demonstrations`, as recorded."""
    if source == "auto":
        source = "minari" if dataset_id is not None else "file" if path is not None else "expert"
    if source == "file":
        if path is None:
            raise ValueError("source='file' needs path, a file written by torchrl_ndi.data.save_demonstrations "
                             "(demonstrations.path=... in the examples).")
        data, metadata = load_demonstrations(path)
        _check_recorded_env(metadata, env_id, str(path))
    elif source == "minari":
        if dataset_id is None:
            raise ValueError("source='minari' needs dataset_id, e.g. mujoco/hopper/expert-v0 "
                             "(demonstrations.dataset_id=... in the examples).")
        data, metadata = load_minari_demonstrations(dataset_id, root=path, reader=reader)
        _check_recorded_env(metadata, env_id, f"The Minari dataset {dataset_id!r}")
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
            "by torchrl_ndi.data.save_demonstrations (demonstrations.path=... in the examples) or a "
            "local Minari dataset (demonstrations=minari demonstrations.dataset_id=...)."
        )
    return select_trajectories(data, num_trajectories, seed=seed)


def _check_recorded_env(metadata: dict, env_id: str, what: str) -> None:
    recorded_on = metadata.get("env_id")
    if recorded_on is not None and recorded_on != env_id:
        raise ValueError(f"{what} holds demonstrations of {recorded_on!r}, not of {env_id!r}.")
