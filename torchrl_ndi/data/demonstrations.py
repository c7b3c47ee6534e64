"""Expert demonstrations: a flat TensorDict of transitions, validated, sub-sampled, saved.

Layout (TorchRL's transition convention, batch dimension = transitions)::

    observation              [N, obs_dim]   float
    action                   [N, act_dim]   float
    trajectory               [N]            int64, which demonstration a transition belongs to
    next/observation         [N, obs_dim]   float
    next/reward              [N, 1]         float (optional)
    next/terminated          [N, 1]         bool  (optional)
    next/truncated           [N, 1]         bool  (optional)
    next/done                [N, 1]         bool  (optional)
"""
from __future__ import annotations

import hashlib
import logging
import os
from pathlib import Path

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey

from torchrl_ndi.atomic_io import atomic_torch_save

__all__ = [
    "validate_transitions",
    "select_trajectories",
    "drop_first_steps",
    "save_demonstrations",
    "load_demonstrations",
    "TRAJECTORY_KEY",
    "tensors_sha256",
]

logger = logging.getLogger(__name__)

TRAJECTORY_KEY = "trajectory"
_FORMAT = "torchrl_ndi.demonstrations/1"


def validate_transitions(
    data: TensorDictBase,
    *,
    observation_key: NestedKey = "observation",
    action_key: NestedKey = "action",
    observation_dim: int | None = None,
    action_dim: int | None = None,
    require_next: bool = False,
    name: str = "demonstrations",
) -> None:
    """Raises a clear error if ``data`` is not a usable set of transitions.

    Checks: it is a TensorDict with one batch dimension and at least one transition;
    the observation and action keys exist, are floating point, have the expected sizes
    and hold no NaN or infinity; with ``require_next``, ``("next", observation_key)``
    exists and matches, and ``("next", "reward")``, where present, is finite too.
    """
    if not isinstance(data, TensorDictBase):
        raise TypeError(f"{name} must be a TensorDict of transitions, got {type(data).__name__}.")
    if data.batch_dims != 1:
        raise ValueError(
            f"{name} must have exactly one batch dimension (transitions), got batch_size "
            f"{tuple(data.batch_size)}; flatten it with data.reshape(-1)."
        )
    if data.shape[0] == 0:
        raise ValueError(f"{name} is empty: it holds no transition. Pass at least one demonstration.")
    keys = [(observation_key, observation_dim), (action_key, action_dim)]
    if require_next:
        next_key = ("next", observation_key) if isinstance(observation_key, str) else ("next", *observation_key)
        keys.append((next_key, observation_dim))
    reward_key = ("next", "reward")
    if require_next and data.get(reward_key, None) is not None:
        keys.append((reward_key, None))
    for key, dim in keys:
        value = data.get(key, None)
        if value is None:
            raise KeyError(
                f"{name} lacks the key {key!r} (it has {sorted(map(str, data.keys(True, True)))})."
            )
        if not value.is_floating_point():
            raise TypeError(f"{name}[{key!r}] must be floating point, got {value.dtype}.")
        if value.ndim != 2:
            raise ValueError(
                f"{name}[{key!r}] must have shape [N, dim], got {tuple(value.shape)}."
            )
        if dim is not None and value.shape[-1] != dim:
            raise ValueError(
                f"{name}[{key!r}] has size {value.shape[-1]} but {dim} was expected: the "
                "demonstrations were recorded on an environment with other spaces."
            )
        bad = ~torch.isfinite(value)
        if bad.any():
            rows = bad.any(-1).nonzero().squeeze(-1)
            raise ValueError(
                f"{name}[{key!r}] holds {int(bad.sum())} NaN or infinite values (first bad "
                f"transitions: {rows[:5].tolist()}); clean the data before fitting."
            )


def _trajectory_ids(data: TensorDictBase) -> torch.Tensor:
    ids = data.get(TRAJECTORY_KEY, None)
    if ids is None:
        raise KeyError(
            f"The demonstrations have no {TRAJECTORY_KEY!r} key, so trajectories cannot be told "
            "apart; add an int64 trajectory index per transition."
        )
    return ids


def select_trajectories(data: TensorDictBase, num_trajectories: int, *, seed: int) -> TensorDictBase:
    """Returns the transitions of ``num_trajectories`` demonstrations drawn without replacement by ``seed``.

    The same ``(data, num_trajectories, seed)`` always gives the same subset, as the
    paper's protocol sub-samples demonstrations per seed.
    """
    ids = _trajectory_ids(data)
    unique = torch.unique(ids)
    if not 1 <= num_trajectories <= unique.numel():
        raise ValueError(
            f"Asked for {num_trajectories} trajectories but the demonstrations hold {unique.numel()}; "
            f"choose a number between 1 and {unique.numel()}."
        )
    generator = torch.Generator().manual_seed(int(seed))
    chosen = unique[torch.randperm(unique.numel(), generator=generator)[:num_trajectories]]
    return data[torch.isin(ids, chosen)]


def drop_first_steps(data: TensorDictBase, num_steps: int) -> TensorDictBase:
    """Returns the transitions without the first ``num_steps`` of each demonstration.

    A demonstration's first steps leave the env's reset state, which every episode starts from: with one
    demonstration they are a few dozen pairs near a pose from which a policy can choose to stay still.
    A density fitted to them rates such a pose as the expert's own lower quartile, where a policy that
    never moves collects it at every step (issue 15's standing Hopper under MADE,
    ``benchmarks/results/standing_trap.md``). The rows of each trajectory must be stored in time order,
    as :func:`~torchrl_ndi.data.collect_demonstrations` and the shipped experts store them.

    Args:
        data: flat demonstrations with a ``"trajectory"`` entry.
        num_steps: transitions dropped from the start of every trajectory; ``0`` keeps them all.

    Raises:
        ValueError: ``num_steps`` is negative, or as long as a trajectory (nothing of it would be left).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.data import drop_first_steps
        >>> demos = TensorDict(observation=torch.arange(6.0)[:, None],
        ...                    trajectory=torch.tensor([0, 0, 0, 1, 1, 1]), batch_size=[6])
        >>> drop_first_steps(demos, 2)["observation"].squeeze(-1).tolist()
        [2.0, 5.0]
    """
    if isinstance(num_steps, bool) or not isinstance(num_steps, int) or num_steps < 0:
        raise ValueError(f"num_steps must be an int >= 0, got {num_steps!r}.")
    ids = _trajectory_ids(data)
    if num_steps == 0:
        return data
    unique, counts = torch.unique(ids, return_counts=True)
    if int(counts.min()) <= num_steps:
        short = unique[counts <= num_steps][:5].tolist()
        raise ValueError(
            f"Dropping the first {num_steps} steps would leave nothing of trajectories {short} (the shortest holds "
            f"{int(counts.min())} transitions); drop fewer steps (demonstrations.skip_first_steps)."
        )
    order = torch.sort(ids, stable=True).indices
    sorted_ids = ids[order]
    group_start = torch.searchsorted(sorted_ids, sorted_ids, side="left")
    step = torch.empty_like(ids)
    step[order] = torch.arange(ids.numel(), device=ids.device) - group_start
    return data[step >= num_steps]


def tensors_sha256(tensors: dict[str, torch.Tensor]) -> str:
    """SHA-256 of named tensors: each name, dtype, shape and raw bytes, in sorted name order."""
    digest = hashlib.sha256()
    for name in sorted(tensors):
        value = tensors[name].detach().cpu().contiguous()
        digest.update(f"{name}|{value.dtype}|{tuple(value.shape)}|".encode())
        digest.update(value.reshape(-1).view(torch.uint8).numpy().tobytes())
    return digest.hexdigest()


def save_demonstrations(data: TensorDictBase, path: str | os.PathLike, *, metadata: dict | None = None) -> Path:
    """Atomically writes demonstrations (plain tensors, loadable with ``weights_only``).

    The file records the SHA-256 of its tensors (:func:`tensors_sha256`), which
    :func:`load_demonstrations` verifies: a flipped byte is refused rather than loaded.
    """
    validate_transitions(data, require_next=True)
    tensors = {".".join(k) if isinstance(k, tuple) else k: v.detach().cpu().contiguous()
               for k, v in data.items(True, True)}
    payload = {
        "format": _FORMAT,
        "batch_size": list(data.batch_size),
        "tensors": tensors,
        "sha256": tensors_sha256(tensors),
        "metadata": dict(metadata or {}),
    }
    return atomic_torch_save(payload, path)


def load_demonstrations(path: str | os.PathLike, *, warn_unverified: bool = True) -> tuple[TensorDict, dict]:
    """Reads a file written by :func:`save_demonstrations`; returns ``(transitions, metadata)``.

    Its recorded SHA-256 is verified. A file written before checksums were recorded loads with a
    warning, unless ``warn_unverified=False`` (the caller verified the whole file, as the shipped
    experts' manifests do).

    Raises:
        ValueError: the file is unreadable, not a demonstration file, fails its checksum, or holds
            invalid transitions (NaN, wrong shapes).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"No demonstration file at {path}.")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:
        raise ValueError(f"{path} is not a readable demonstration file (truncated or corrupted?): {err}") from err
    if not isinstance(payload, dict) or payload.get("format") != _FORMAT:
        raise ValueError(f"{path} is not a demonstration file written by save_demonstrations.")
    recorded = payload.get("sha256")
    if recorded is None and warn_unverified:
        logger.warning("%s has no checksum (written before checksums were recorded): loaded unverified; "
                       "save it again with save_demonstrations to add one", path)
    elif recorded is not None and tensors_sha256(payload["tensors"]) != recorded:
        raise ValueError(
            f"{path} fails its checksum: its tensors changed after it was written (a corrupted copy or an "
            "edit). Record the demonstrations again (save_demonstrations), or restore a good copy."
        )
    tensors = {tuple(k.split(".")) if "." in k else k: v for k, v in payload["tensors"].items()}
    data = TensorDict(batch_size=payload["batch_size"])
    for k, v in tensors.items():
        data.set(k, v)
    validate_transitions(data, require_next=True, name=str(path))
    return data, payload["metadata"]
