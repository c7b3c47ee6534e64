"""Atomic file writes: write to a temporary file in the same folder, then rename.

An interrupted save (a killed job, a full disk) leaves the previous file intact and no
half-written file under the final name. A writer killed mid-write (``kill -9``) cannot delete
its temporary file; the next write to the same path does (the writer's pid is in its name).
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import torch

__all__ = ["atomic_torch_save", "atomic_write_text", "remove_stale_temporaries", "remove_stale_temporaries_in"]


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temporaries(path: str | os.PathLike) -> int:
    """Deletes the temporary files of ``path`` left by writers that died mid-write (``kill -9``,
    an out-of-memory kill): those whose writer's pid, recorded in the name, no longer runs.
    A full Hopper buffer's checkpoint is 125 MB, a Humanoid one 2.7 GB, so each left-over counts.
    Returns the number removed."""
    path = Path(path)
    removed = 0
    for tmp in path.parent.glob(f".{path.name}.*.tmp"):
        parts = tmp.name[len(path.name) + 2:].split(".")
        if parts and parts[0].isdigit() and int(parts[0]) != os.getpid() and not _pid_alive(int(parts[0])):
            tmp.unlink(missing_ok=True)
            removed += 1
    return removed


def remove_stale_temporaries_in(directory: str | os.PathLike) -> int:
    """:func:`remove_stale_temporaries` for every file of ``directory`` (files written under new
    names each time, like replay-buffer blocks). Returns the number removed."""
    removed = 0
    for tmp in Path(directory).glob(".*.tmp"):
        parts = tmp.name[:-len(".tmp")].split(".")  # "", name..., pid, mkstemp's random part (no dots)
        if len(parts) >= 3 and parts[-2].isdigit():
            pid = int(parts[-2])
            if pid != os.getpid() and not _pid_alive(pid):
                tmp.unlink(missing_ok=True)
                removed += 1
    return removed


def _atomic_write(path: str | os.PathLike, write) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def atomic_torch_save(obj: Any, path: str | os.PathLike) -> Path:
    """``torch.save`` to ``path`` atomically. Returns the path."""
    return _atomic_write(path, lambda f: torch.save(obj, f))


def atomic_write_text(text: str, path: str | os.PathLike) -> Path:
    """Writes ``text`` (UTF-8) to ``path`` atomically. Returns the path.

    The text comes first (``torch.save``'s order, not ``Path.write_text``'s receiver): a ``text`` that
    is not a string, or a ``path`` with a line break in it, is refused as the two swapped.

    Examples:
        >>> import tempfile
        >>> from pathlib import Path
        >>> from torchrl_ndi.atomic_io import atomic_write_text
        >>> atomic_write_text("a\\nb\\n", Path(tempfile.mkdtemp()) / "x.txt").read_text()
        'a\\nb\\n'
    """
    if not isinstance(text, str):
        raise TypeError(f"atomic_write_text(text, path) takes the text first; got a {type(text).__name__} for the "
                        f"text ({text!r}).")
    if "\n" in os.fspath(path):
        raise ValueError("atomic_write_text(text, path): the path has a line break in it, so the arguments look "
                         f"swapped (path starts {os.fspath(path)[:40]!r}); the text comes first.")
    return _atomic_write(path, lambda f: f.write(text.encode("utf-8")))
