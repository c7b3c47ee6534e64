"""A run folder's owner and identity: one writer at a time, and never reused under another config."""
from __future__ import annotations

import fcntl
import hashlib
import json
import logging
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from torchrl_ndi.atomic_io import atomic_write_text

__all__ = ["RunFolder", "RunFolderError", "RunConfigMismatch", "VOLATILE_KEYS", "flatten_config"]

log = logging.getLogger(__name__)

#: Settings that may change between a run and its resumption: how long it runs, how it shows
#: progress or logs, where and on how many threads it computes. Anything else changes the run.
VOLATILE_KEYS: tuple[str, ...] = (
    "sac.total_frames", "total_frames", "progress", "threads", "device", "checkpoint.resume",
    "checkpoint.allow_config_change", "checkpoint.interval", "logger.backend", "logger.log_dir", "logger.exp_name",
    "eval.episodes",
)

CONFIG_FILE = "run_config.json"
LOCK_FILE = ".lock"


class RunFolderError(RuntimeError):
    """The run folder cannot be used by this process (another writer holds it)."""


class RunConfigMismatch(ValueError):
    """The run folder was written under another configuration."""


def flatten_config(config: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}``; lists and scalars are leaves."""
    flat: dict[str, Any] = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat |= flatten_config(value, f"{name}.")
        else:
            flat[name] = value
    return flat


def _identity(flat: Mapping[str, Any], volatile: Iterable[str]) -> dict[str, Any]:
    skip = set(volatile)
    return {k: flat[k] for k in sorted(flat) if k not in skip and not k.startswith("hydra.")}


def _digest(identity: Mapping[str, Any]) -> str:
    return hashlib.sha256(json.dumps(identity, sort_keys=True, default=str).encode()).hexdigest()


class RunFolder:
    """Claims a run folder for one training process and ties it to one configuration.

    Two defects this prevents (issue 16): a second process writing the same folder (its logs and
    checkpoints interleaved with the first's), and a folder silently reused under another config
    (a resumed run that trains nothing, keeps the old density and is then labelled with the new
    settings). :meth:`claim` takes an exclusive ``flock`` on ``<folder>/.lock``, held until
    :meth:`release` or the process ends (the OS drops it even after ``kill -9``), and compares the
    resolved config with the one stored in ``run_config.json`` by the folder's first run; only
    :data:`VOLATILE_KEYS` (run length, logging, device, threads) may differ.

    Args:
        path: the run folder.

    Examples:
        >>> import tempfile
        >>> from torchrl_ndi.training import RunFolder, RunConfigMismatch
        >>> folder = tempfile.mkdtemp()
        >>> run = RunFolder.claim(folder, {"reward": {"lambda_f": 0.005}, "sac": {"total_frames": 100}})
        >>> run.release()
        >>> run = RunFolder.claim(folder, {"reward": {"lambda_f": 0.005}, "sac": {"total_frames": 900}})
        >>> run.release()
        >>> try:
        ...     RunFolder.claim(folder, {"reward": {"lambda_f": 0.5}, "sac": {"total_frames": 900}})
        ... except RunConfigMismatch as err:
        ...     print(str(err).splitlines()[1])
          reward.lambda_f: 0.005 in the folder, now 0.5
    """

    def __init__(self, path: str | os.PathLike, fd: int, digest: str) -> None:
        self.path = Path(path)
        self._fd: int | None = fd
        self.digest = digest

    @classmethod
    def claim(
        cls,
        path: str | os.PathLike,
        config: Mapping[str, Any],
        *,
        allow_config_change: bool = False,
        volatile: Iterable[str] = VOLATILE_KEYS,
    ) -> RunFolder:
        """Locks ``path`` (created if needed) and checks or records its configuration.

        Args:
            path: the run folder.
            config: the run's resolved configuration (a nested mapping of plain values).

        Keyword Args:
            allow_config_change: resume even if the config differs (the differences are logged
                and the stored config is replaced); for a deliberate change such as a new rate.
            volatile: keys that may differ between a run and its resumption.

        Raises:
            RunFolderError: another process holds the folder.
            RunConfigMismatch: the folder was written under another configuration. A key that only one
                of the two configs has, at ``None`` (an option added later and left unset, whose ``None``
                is the earlier behaviour), is not a difference.
        """
        folder = Path(path)
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(folder / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "another process"
            os.close(fd)
            raise RunFolderError(
                f"The run folder {folder} is in use by {holder}: one writer at a time. Wait for it, stop it, "
                "or give this run its own folder (another logger.exp_name or seed)."
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()}\n".encode(), 0)
        try:
            identity = _identity(flatten_config(config), volatile)
            stored_path = folder / CONFIG_FILE
            if stored_path.exists():
                try:
                    stored = json.loads(stored_path.read_text())["config"]
                except (ValueError, KeyError) as err:
                    raise RunConfigMismatch(f"{stored_path} is unreadable ({err}); delete it only if this folder's "
                                            "runs used the current config.") from err
                stored = _identity(stored, volatile)
                # an option added after the folder's run began, left at null (each such option's "off", the earlier
                # behaviour: reward.ceiling_quantile, density.dsm_noise), is the same run
                diff = [k for k in sorted(set(stored) | set(identity))
                        if stored.get(k, None) != identity.get(k, None)]
                if diff:
                    lines = [f"  {k}: {stored.get(k, '<unset>')!r} in the folder, now {identity.get(k, '<unset>')!r}"
                             for k in diff]
                    if not allow_config_change:
                        raise RunConfigMismatch(
                            f"The run folder {folder} holds a run with another configuration:\n" + "\n".join(lines)
                            + "\nGive the new config its own folder (another logger.exp_name or seed), delete the "
                            "folder, or resume it anyway with checkpoint.allow_config_change=true."
                        )
                    log.warning("resuming %s under a changed configuration (allowed):\n%s", folder, "\n".join(lines))
            digest = _digest(identity)
            if not stored_path.exists() or allow_config_change:
                atomic_write_text(json.dumps({"sha256": digest, "config": identity}, indent=1, default=str) + "\n",
                                  stored_path)
        except BaseException:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
            raise
        return cls(folder, fd, digest)

    def release(self) -> None:
        """Drops the lock (the process's exit drops it too)."""
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> RunFolder:
        return self

    def __exit__(self, *exc) -> None:
        self.release()
