"""The shipped experts' demonstrations as Minari datasets (``torchrl-ndi export-minari``)."""
from __future__ import annotations

import os
import re
from pathlib import Path

from torchrl_ndi.data.minari_format import save_minari_dataset
from torchrl_ndi.experts.store import _manifest, load_shipped_demonstrations

__all__ = ["export_minari", "default_minari_id"]


def default_minari_id(env_id: str) -> str:
    """``"torchrl-ndi/<task>/expert-v0"`` for an env id, e.g. ``Hopper-v5`` -> ``torchrl-ndi/hopper-v5/expert-v0``.

    The task keeps its version (the v5 MuJoCo tasks differ from the v2-v4 ones Minari's own
    ``mujoco/*`` datasets were recorded on); the dataset's own version is the last ``-v0``.

    Examples:
        >>> from torchrl_ndi.experts import default_minari_id
        >>> default_minari_id("Hopper-v5")
        'torchrl-ndi/hopper-v5/expert-v0'
    """
    task = re.sub(r"[^a-z0-9-]+", "-", env_id.split("/")[-1].lower()).strip("-")
    return f"torchrl-ndi/{task}/expert-v0"


def export_minari(
    env_id: str,
    *,
    root: str | os.PathLike | None = None,
    dataset_id: str | None = None,
    experts_root: str | os.PathLike | None = None,
) -> Path:
    """Writes every demonstration of ``env_id``'s shipped expert as one Minari dataset; returns its folder.

    The trajectories are the manifest's (shipped and, where the manifest records more, generated
    from the expert with their recorded seeds), in their recorded order, one Minari episode each.

    Keyword Args:
        root: the folder holding Minari datasets (default: ``$MINARI_DATASETS_PATH`` or
            ``~/.minari/datasets``).
        dataset_id: the dataset id. Default :func:`default_minari_id`.
        experts_root: where the experts live (default: the package's shipped ones).
    """
    manifest, _ = _manifest(env_id, experts_root)
    data = load_shipped_demonstrations(env_id, num_trajectories=manifest.num_trajectories, seed=0, root=experts_root)
    return save_minari_dataset(
        data, dataset_id or default_minari_id(env_id), root=root, env_id=env_id, algorithm_name="SAC expert",
        author="torchrl-ndi",
        description=(f"{manifest.num_trajectories} demonstrations of the SAC expert shipped with torchrl-ndi for "
                     f"{env_id}; its manifest: deterministic return {manifest.expert_return_mean:.1f} +- "
                     f"{manifest.expert_return_std:.1f}, uniform-random {manifest.random_return_mean:.1f}."),
    )
