"""Resumable training checkpoints, written atomically and read back without pickle."""
from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any, Protocol

import torch

from torchrl_ndi.atomic_io import atomic_torch_save

__all__ = ["Checkpointer", "ReplayBufferState"]

logger = logging.getLogger(__name__)


def _summary(err: BaseException) -> str:
    """The gist of a torch error: its first two lines, up to the first sentence end, at most 200 chars."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    text = " ".join(lines[:2]) or type(err).__name__
    return text.split(". ")[0][:200]


class _Stateful(Protocol):
    def state_dict(self) -> dict: ...

    def load_state_dict(self, state_dict: dict) -> Any: ...


class ReplayBufferState:
    """Checkpoints the *filled* part of a replay buffer (not its whole pre-allocated capacity).

    ``ReplayBuffer.state_dict()`` of a :class:`~torchrl.data.LazyTensorStorage` holds the
    full capacity (a 1M-transition buffer is saved whole after 1k steps); this adapter
    saves the stored rows and the writer's cursor only, so checkpoints grow with the data.

    Args:
        replay_buffer: a replay buffer with a tensor storage and a round-robin writer.
    """

    def __init__(self, replay_buffer) -> None:
        self.replay_buffer = replay_buffer

    def state_dict(self) -> dict:
        rb = self.replay_buffer
        n = len(rb)
        # clone: the rows are views of the pre-allocated storage, which torch.save would write whole
        rows = rb.storage[:n].clone().to_dict() if n else {}
        return {"rows": rows, "size": n, "writer": rb._writer.state_dict()}

    def load_state_dict(self, state_dict: dict) -> None:
        from tensordict import TensorDict

        rb = self.replay_buffer
        rb.empty()
        n = int(state_dict["size"])
        if n:
            rb.extend(TensorDict(state_dict["rows"], batch_size=[n]))
        rb._writer.load_state_dict(state_dict["writer"])


class Checkpointer:
    """Saves and restores the ``state_dict`` of every named object of a run in one file.

    The file is replaced atomically (write, then rename), so a run killed while saving
    keeps its previous checkpoint. It is read with ``torch.load(weights_only=True)``.
    The torch RNG state is saved too; an environment's own RNG is not (Gymnasium does not
    expose it), so a resumed run reseeds its env and is repeatable but not bitwise equal to
    an uninterrupted one.

    Args:
        path: the checkpoint file.

    Examples:
        >>> import tempfile, torch
        >>> from torchrl_ndi.training import Checkpointer
        >>> net = torch.nn.Linear(2, 2)
        >>> ckpt = Checkpointer(tempfile.mkdtemp() + "/ckpt.pt")
        >>> _ = ckpt.save({"net": net}, step=10)
        >>> ckpt.restore({"net": net})["step"]
        10
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)

    def exists(self) -> bool:
        return self.path.is_file()

    def save(self, objects: dict[str, _Stateful], **counters: int | float) -> Path:
        """Writes ``{name: obj.state_dict()}``, the given counters and the torch RNG state."""
        payload = {
            "objects": {name: obj.state_dict() for name, obj in objects.items()},
            "counters": dict(counters),
            "torch_rng": torch.get_rng_state(),
        }
        path = atomic_torch_save(payload, self.path)
        logger.info("checkpoint written to %s (%s)", path, counters)
        return path

    def _load(self) -> dict:
        if not self.exists():
            raise FileNotFoundError(f"No checkpoint at {self.path}.")
        try:
            payload = torch.load(self.path, map_location="cpu", weights_only=True)
        except Exception as err:  # torch raises RuntimeError, UnpicklingError, EOFError... for bad files
            raise ValueError(
                f"The checkpoint {self.path} is unreadable ({type(err).__name__}: {_summary(err)}); it is truncated, "
                "corrupt or not a checkpoint. Delete it to restart the run from scratch, or put back a good copy."
            ) from None
        if not isinstance(payload, dict) or not isinstance(payload.get("objects"), dict):
            raise ValueError(f"{self.path} is not a checkpoint written by Checkpointer.save (no 'objects' entry).")
        return payload

    def copy_without(self, path: str | os.PathLike, names: set[str] | frozenset[str]) -> Path:
        """Writes a copy of the checkpoint without the named objects (e.g. a light copy without
        the replay buffer, small enough to keep in a repository); returns its path."""
        payload = self._load()
        payload["objects"] = {k: v for k, v in payload["objects"].items() if k not in set(names)}
        return atomic_torch_save(payload, path)

    def restore(self, objects: dict[str, _Stateful], *, optional: frozenset[str] | set[str] = frozenset()) -> dict:
        """Loads every named object from the checkpoint; returns the saved counters.

        Names in ``optional`` may be absent from the checkpoint (e.g. the replay buffer of a
        light checkpoint, see :meth:`save`); those objects keep their current state.
        Optimisers get their saved moments and step counts but keep their current learning
        rates, so a run resumed with a smaller ``lr`` uses it.

        Raises:
            FileNotFoundError: there is no checkpoint.
            ValueError: the file is unreadable (truncated, corrupt), or a saved state does not fit
                its object (a setting that shapes it changed); the message names the file.
            KeyError: the checkpoint lacks one of ``objects`` (it belongs to another run).
        """
        payload = self._load()
        skipped = (set(objects) - set(payload["objects"])) & set(optional)
        if skipped:
            logger.warning("checkpoint %s has no %s: left as they are", self.path, sorted(skipped))
            objects = {k: v for k, v in objects.items() if k not in skipped}
        missing = set(objects) - set(payload["objects"])
        if missing:
            raise KeyError(
                f"The checkpoint {self.path} has no state for {sorted(missing)}; it was written by "
                "another kind of run. Use another run folder or delete the checkpoint."
            )
        for name, obj in objects.items():
            # an optimiser keeps the learning rates it was built with (its load_state_dict would
            # bring back the saved ones): a run resumed with a new rate uses it
            lrs = [group["lr"] for group in obj.param_groups] if isinstance(obj, torch.optim.Optimizer) else None
            try:
                obj.load_state_dict(payload["objects"][name])
            except (RuntimeError, ValueError, KeyError) as err:
                raise ValueError(
                    f"The checkpoint {self.path} does not fit this run's {name!r} ({_summary(err)}): a setting that shapes "
                    "it (a network size, the density model, the optimizer layout) changed since it was written. "
                    "Restore the old setting, or start a new run folder (another logger.exp_name or seed)."
                ) from None
            if lrs is not None:
                for group, lr in zip(obj.param_groups, lrs):
                    group["lr"] = lr
        torch.set_rng_state(payload["torch_rng"])
        return payload["counters"]
