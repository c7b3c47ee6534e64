"""Resumable training checkpoints, written atomically and read back without pickle."""
from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any, Protocol

import torch

from torchrl_ndi.atomic_io import atomic_torch_save, remove_stale_temporaries_in

__all__ = ["Checkpointer", "CheckpointDataError", "ReplayBufferState"]

logger = logging.getLogger(__name__)


def _summary(err: BaseException) -> str:
    """The gist of a torch error: its first two lines, up to the first sentence end, at most 200 chars."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    text = " ".join(lines[:2]) or type(err).__name__
    return text.split(". ")[0][:200]


class CheckpointDataError(ValueError):
    """A file that a checkpoint refers to (a replay-buffer block) is missing or does not match it."""


class _Stateful(Protocol):
    def state_dict(self) -> dict: ...

    def load_state_dict(self, state_dict: dict) -> Any: ...


class ReplayBufferState:
    """Checkpoints the *filled* part of a replay buffer (not its whole pre-allocated capacity).

    ``ReplayBuffer.state_dict()`` of a :class:`~torchrl.data.LazyTensorStorage` holds the
    full capacity (a 1M-transition buffer is saved whole after 1k steps); this adapter saves
    the stored rows and the writer's cursor only, so checkpoints grow with the data.

    Two layouts:

    * ``directory=None``: the rows go into the checkpoint file itself (a copy of the filled
      part is made at each save, and the whole of it is rewritten each time).
    * ``directory``: the rows go into block files of ``block_rows`` rows in that folder, and a
      save rewrites only the blocks whose content changed since the previous save (a float64
      sum of each entry of the block tells), so an unchanged block is never written twice and
      the extra memory of a save is one block, not the buffer. The checkpoint holds the list of
      block files; a block is written under a new name, never over a file that the last
      checkpoint lists, so a run killed during a save keeps a consistent previous checkpoint.
      Files that neither the last nor the new checkpoint lists are deleted.

    Args:
        replay_buffer: a replay buffer with a tensor storage and a round-robin writer.

    Keyword Args:
        directory: where the block files go (``None``: inside the checkpoint).
        block_rows: rows per block file. Default 65536.

    Examples:
        >>> import tempfile, torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import LazyTensorStorage, ReplayBuffer
        >>> from torchrl_ndi.training import ReplayBufferState
        >>> rb = ReplayBuffer(storage=LazyTensorStorage(1000))
        >>> _ = rb.extend(TensorDict({"x": torch.arange(300.0)}, batch_size=[300]))
        >>> state = ReplayBufferState(rb, directory=tempfile.mkdtemp(), block_rows=128)
        >>> listing = state.state_dict()
        >>> [block["rows"] for block in listing["blocks"]]
        [128, 128, 44]
        >>> _ = rb.extend(TensorDict({"x": torch.arange(10.0)}, batch_size=[10]))
        >>> sorted(state.state_dict()["written"])  # only the last block changed
        [2]
    """

    def __init__(self, replay_buffer, *, directory: str | os.PathLike | None = None, block_rows: int = 65536) -> None:
        if block_rows < 1:
            raise ValueError(f"block_rows must be >= 1, got {block_rows}.")
        self.replay_buffer = replay_buffer
        self.directory = None if directory is None else Path(directory)
        self.block_rows = int(block_rows)
        self._committed: list[dict] = []  # the block listing of the last checkpoint (saved or restored)
        self._save_id = 0

    def state_dict(self) -> dict:
        rb = self.replay_buffer
        n = len(rb)
        if self.directory is None:
            # clone: the rows are views of the pre-allocated storage, which torch.save would write whole
            rows = rb.storage[:n].clone().to_dict() if n else {}
            return {"rows": rows, "size": n, "writer": rb.writer.state_dict()}
        self.directory.mkdir(parents=True, exist_ok=True)
        self._save_id += 1
        previous = {block["index"]: block for block in self._committed}
        blocks, written = [], []
        for index, start in enumerate(range(0, n, self.block_rows)):
            view = rb.storage[start:min(start + self.block_rows, n)]
            fingerprint = _fingerprint(view)
            old = previous.get(index)
            if old is not None and old["rows"] == view.shape[0] and old["fingerprint"] == fingerprint \
                    and (self.directory / old["file"]).exists():
                blocks.append(old)
                continue
            name = f"block{index:05d}_{self._save_id:06d}.pt"
            atomic_torch_save(view.to("cpu").clone().to_dict(), self.directory / name)
            blocks.append({"index": index, "file": name, "rows": int(view.shape[0]), "fingerprint": fingerprint})
            written.append(index)
        keep = {block["file"] for block in blocks} | {block["file"] for block in self._committed}
        self._remove_unlisted(keep)
        self._committed = blocks
        return {"blocks": blocks, "size": n, "writer": rb.writer.state_dict(), "save_id": self._save_id,
                "written": written}

    def load_state_dict(self, state_dict: dict) -> None:
        from tensordict import TensorDict

        rb = self.replay_buffer
        rb.empty()
        n = int(state_dict["size"])
        if "rows" in state_dict:  # saved inside the checkpoint
            if n:
                rb.extend(TensorDict(state_dict["rows"], batch_size=[n]))
        else:
            if self.directory is None:
                raise CheckpointDataError("This checkpoint keeps its replay buffer in block files: give ReplayBufferState "
                                 "the directory they were written to.")
            for block in state_dict["blocks"]:
                path = self.directory / block["file"]
                if not path.exists():
                    raise CheckpointDataError(f"The replay-buffer block {path} that the checkpoint lists is missing; restore "
                                     "it, or delete the checkpoint to restart the run from scratch.")
                rows = torch.load(path, map_location="cpu", weights_only=True)
                rb.extend(TensorDict(rows, batch_size=[block["rows"]]))
            if len(rb) != n:
                raise CheckpointDataError(f"The replay-buffer blocks in {self.directory} hold {len(rb)} rows, the checkpoint "
                                 f"says {n}.")
            self._committed = list(state_dict["blocks"])
            self._save_id = int(state_dict.get("save_id", 0))
            self._remove_unlisted({block["file"] for block in self._committed})
        rb.writer.load_state_dict(state_dict["writer"])

    def _remove_unlisted(self, keep: set[str]) -> None:
        for path in self.directory.glob("block*.pt"):
            if path.name not in keep:
                path.unlink(missing_ok=True)
        remove_stale_temporaries_in(self.directory)  # blocks of a writer killed mid-write


def _fingerprint(view) -> list[float]:
    """A float64 sum of every entry of a block of rows (in key order): what changes when a row does."""
    return [float(t.sum(dtype=torch.float64)) for _, t in sorted(view.items(True, True), key=lambda kv: str(kv[0]))]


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
                "another kind of run, or it is a light copy written without them (Checkpointer.copy_without, "
                "pack_run), which this script cannot resume. Use another run folder or delete the checkpoint."
            )
        for name, obj in objects.items():
            # an optimiser keeps the learning rates it was built with (its load_state_dict would
            # bring back the saved ones): a run resumed with a new rate uses it
            lrs = [group["lr"] for group in obj.param_groups] if isinstance(obj, torch.optim.Optimizer) else None
            try:
                obj.load_state_dict(payload["objects"][name])
            except CheckpointDataError:
                raise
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
