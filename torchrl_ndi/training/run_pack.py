"""A light copy of a run folder, small enough to keep in a repository, and its way back.

A long run spans several sessions on machines whose disks do not last (issue 15: a session found
its run folders gone, and with them a 620k-step run). The run folder's replay buffer is what makes
it heavy (tens of MB to GB); everything else, the networks, optimisers, density, best policy and
logs, is a few MB. :func:`pack_run` writes that rest, with the checkpoint's light copy
(:meth:`~torchrl_ndi.training.Checkpointer.copy_without` the replay buffer), and
:func:`unpack_run` puts it back where a training script resumes from it. A script that accepts a
light checkpoint (``examples/ndi_sac.py``, ``examples/ndi_sac_lockstep.py``) refills the buffer with
the restored policy before its updates go on, so the resumed run is repeatable but not the one an
uninterrupted run would be. A lock-step group (issue 20) keeps its one checkpoint in the group's
folder and each seed's logs, density and policies in a folder beside it: ``members`` packs those
with it, and :func:`unpack_run` puts them back beside the group's.
"""
from __future__ import annotations

import json
import logging
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path

import torch

from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.training.checkpoint import Checkpointer

__all__ = ["pack_run", "unpack_run", "unpack_runs", "checkpoint_frames", "PACK_FILE", "PACK_EXCLUDE", "LIGHT_OMITS"]

log = logging.getLogger(__name__)

#: What a pack leaves out of the run folder besides the full checkpoint: the replay buffer's block
#: files and the writer's lock.
PACK_EXCLUDE: tuple[str, ...] = ("replay_buffer", ".lock")
#: The checkpoint objects a light copy is written without.
LIGHT_OMITS: frozenset[str] = frozenset({"replay_buffer"})
#: The file that marks a packed folder, with the frames of its checkpoint and where it came from.
PACK_FILE = "packed.json"
CHECKPOINT = "checkpoint.pt"
#: Inside a pack, the folder that holds the run's member folders (a lock-step group's seed folders).
MEMBERS = "members"


def checkpoint_frames(run_dir: str | os.PathLike) -> int | None:
    """The env frames of the run folder's checkpoint, or ``None`` when it has none."""
    path = Path(run_dir) / CHECKPOINT
    if not path.is_file():
        return None
    payload = torch.load(path, map_location="cpu", weights_only=True)
    return int(payload["counters"]["frames"])


def _copy_tree(src: Path, dst: Path, exclude: Iterable[str]) -> None:
    skip = set(exclude) | {CHECKPOINT}
    for item in sorted(src.iterdir()):
        if item.name in skip:
            continue
        if item.is_dir():
            shutil.copytree(item, dst / item.name, ignore=shutil.ignore_patterns(".lock"))
        else:
            shutil.copy2(item, dst / item.name)


def _write_dir(dest: Path, fill: Callable[[Path], None]) -> None:
    """Fills a new folder beside ``dest`` with ``fill``, then moves it to ``dest``, replacing an older
    ``dest`` without a moment with neither; a failed fill leaves ``dest`` as it was."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", dir=dest.parent))
    try:
        fill(tmp)
        old = dest.with_name(dest.name + ".old")
        if old.exists():
            shutil.rmtree(old)
        if dest.exists():
            dest.rename(old)
        tmp.rename(dest)
        if old.exists():
            shutil.rmtree(old)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def pack_run(run_dir: str | os.PathLike, dest: str | os.PathLike, *,
             exclude: Iterable[str] = PACK_EXCLUDE, members: Iterable[str | os.PathLike] = ()) -> Path:
    """Writes a light copy of a run folder to ``dest`` (replaced whole if it exists); returns ``dest``.

    The copy holds every file of the run folder except those named in ``exclude`` (the replay
    buffer's blocks and the lock), with its checkpoint written without the replay buffer, and a
    ``packed.json`` naming the checkpoint's frames, the source folder and the members. Pack a
    stopped run: a running one may be writing a log line or its next checkpoint while the copy is made.

    Args:
        run_dir: a run folder with a ``checkpoint.pt``.
        dest: the light copy's folder.

    Keyword Args:
        exclude: names of files or folders in ``run_dir`` (and in each member) left out.
        members: folders beside ``run_dir`` that belong to its run and hold no checkpoint of their
            own: a lock-step group's seed folders (``examples/ndi_sac_lockstep.py``). Each is copied
            under ``members/<its name>`` in the pack.

    Raises:
        FileNotFoundError: ``run_dir`` has no checkpoint, or a member is not a folder.
        ValueError: a member is not beside ``run_dir``, or has a checkpoint of its own (pack it as a run).

    Examples:
        >>> import tempfile, torch
        >>> from pathlib import Path
        >>> from torchrl_ndi.training import Checkpointer, pack_run, unpack_run, checkpoint_frames
        >>> run = Path(tempfile.mkdtemp())
        >>> net, big = torch.nn.Linear(2, 2), torch.nn.Linear(300, 300)  # big: the "replay buffer"
        >>> _ = Checkpointer(run / "checkpoint.pt").save({"net": net, "replay_buffer": big}, frames=5000)
        >>> _ = (run / "density.pt").write_bytes(b"fit")
        >>> packed = pack_run(run, Path(tempfile.mkdtemp()) / "pack")
        >>> sorted(p.name for p in packed.iterdir())
        ['checkpoint.pt', 'density.pt', 'packed.json']
        >>> back = unpack_run(packed, Path(tempfile.mkdtemp()) / "run")
        >>> checkpoint_frames(back), sorted(torch.load(back / "checkpoint.pt")["objects"])
        (5000, ['net'])
    """
    src, dest = Path(run_dir), Path(dest)
    frames = checkpoint_frames(src)
    if frames is None:
        raise FileNotFoundError(f"{src} has no {CHECKPOINT} to pack: pack a run folder after its first checkpoint.")
    member_dirs = [Path(m) for m in members]
    for member in member_dirs:
        if not member.is_dir():
            raise FileNotFoundError(f"member {member} of {src} is not a folder.")
        if member.resolve().parent != src.resolve().parent or member.resolve() == src.resolve():
            raise ValueError(f"member {member} is not a folder beside {src}: unpack_run puts members back beside "
                             "the run folder, so only those can be packed with it.")
        if checkpoint_frames(member) is not None:
            raise ValueError(f"member {member} has a checkpoint of its own: pack it as a run of its own.")

    def fill(tmp: Path) -> None:
        _copy_tree(src, tmp, exclude)
        Checkpointer(src / CHECKPOINT).copy_without(tmp / CHECKPOINT, LIGHT_OMITS)
        for member in member_dirs:
            (tmp / MEMBERS / member.name).mkdir(parents=True)
            _copy_tree(member, tmp / MEMBERS / member.name, exclude)
        atomic_write_text(json.dumps({"frames": frames, "source": str(src.resolve()), "omitted": sorted(LIGHT_OMITS),
                                      "members": [m.name for m in member_dirs]}, indent=1) + "\n", tmp / PACK_FILE)

    _write_dir(dest, fill)
    log.info("packed %s (checkpoint at %d frames) into %s", src, frames, dest)
    return dest


def unpack_run(packed_dir: str | os.PathLike, run_dir: str | os.PathLike, *, overwrite: bool = False) -> Path:
    """Puts a light copy written by :func:`pack_run` back as a run folder; returns ``run_dir``.

    The run then resumes from the light checkpoint when its script accepts one. An existing
    ``run_dir`` is replaced only with ``overwrite=True``, and never when its own checkpoint is at
    least as far as the pack's (that would throw away steps the pack does not have). The pack's
    members (``pack_run(members=...)``) go back beside ``run_dir``, each replacing a folder of its
    name there under the same rule as ``run_dir``'s.

    Args:
        packed_dir: a folder written by :func:`pack_run`.
        run_dir: where the run folder goes.

    Keyword Args:
        overwrite: replace an existing ``run_dir`` whose checkpoint is behind the pack's (or absent).

    Raises:
        FileNotFoundError: ``packed_dir`` is not a pack (no ``packed.json`` or checkpoint).
        FileExistsError: ``run_dir`` exists, and ``overwrite`` is off or its checkpoint is not behind.
    """
    packed, target = Path(packed_dir), Path(run_dir)
    if not (packed / PACK_FILE).is_file() or not (packed / CHECKPOINT).is_file():
        raise FileNotFoundError(f"{packed} is not a packed run folder (no {PACK_FILE} or {CHECKPOINT}); "
                                "write one with pack_run.")
    record = json.loads((packed / PACK_FILE).read_text())
    frames = int(record["frames"])
    members = list(record.get("members", []))  # packs written before members existed have none
    if target.exists():
        there = checkpoint_frames(target)
        if there is not None and there >= frames:
            raise FileExistsError(f"{target} already has a checkpoint at {there} frames, the pack's is at {frames}: "
                                  "resume that folder instead, or move it away first.")
        if not overwrite:
            raise FileExistsError(f"{target} exists (checkpoint at {there} frames, the pack's at {frames}); pass "
                                  "overwrite=True to replace it with the pack.")

    for name in members:
        if (target.parent / name).exists() and not target.exists() and not overwrite:
            raise FileExistsError(f"{target.parent / name} exists, a member of the pack; pass overwrite=True to "
                                  "replace it with the pack's copy.")

    def fill(tmp: Path) -> None:
        _copy_tree(packed, tmp, (PACK_FILE, MEMBERS))
        shutil.copy2(packed / CHECKPOINT, tmp / CHECKPOINT)

    for name in members:  # the members first: a group folder never resumes without its seeds' folders
        _write_dir(target.parent / name, lambda tmp, name=name: _copy_tree(packed / MEMBERS / name, tmp, ()))
    _write_dir(target, fill)
    log.info("unpacked %s (light checkpoint at %d frames) into %s", packed, frames, target)
    return target


def unpack_runs(packed_root: str | os.PathLike, runs_root: str | os.PathLike, *,
                pattern: str) -> list[tuple[Path, int, bool]]:
    """:func:`unpack_run` for every pack under ``packed_root`` matching ``pattern``, each to the same relative path
    under ``runs_root``; returns ``(run folder, its checkpoint's frames, whether it was unpacked)`` for each.

    A run folder already at or beyond its pack is left as it is (and listed with its own frames): a benchmark's
    ``unpack`` can be run at the start of every session, whether the machine's run folders survived or not.

    Args:
        packed_root: the folder the packs were written under (e.g. a benchmark's ``benchmarks/checkpoints/<name>``).
        runs_root: the folder of the run folders.

    Keyword Args:
        pattern: a :meth:`pathlib.Path.glob` pattern, relative to ``packed_root``, matching the packs.

    Examples:
        >>> import tempfile, torch
        >>> from pathlib import Path
        >>> from torchrl_ndi.training import Checkpointer, pack_run, unpack_runs
        >>> tmp = Path(tempfile.mkdtemp())
        >>> run = tmp / "runs" / "Task-v0" / "seed0"
        >>> _ = Checkpointer(run / "checkpoint.pt").save({"model": torch.nn.Linear(2, 2)}, frames=300)
        >>> _ = pack_run(run, tmp / "packs" / "Task-v0" / "seed0")
        >>> [(p.relative_to(tmp).as_posix(), f, u) for p, f, u in unpack_runs(tmp / "packs", tmp / "new", pattern="*/seed*")]
        [('new/Task-v0/seed0', 300, True)]
        >>> sorted(torch.load(tmp / "new" / "Task-v0" / "seed0" / "checkpoint.pt")["objects"])
        ['model']
        >>> unpack_runs(tmp / "packs", tmp / "new", pattern="*/seed*")[0][1:]  # at its pack already: left as it is
        (300, False)
    """
    packed_root, runs_root = Path(packed_root), Path(runs_root)
    done = []
    for packed in sorted(packed_root.glob(pattern)):
        target = runs_root / packed.relative_to(packed_root)
        try:
            unpack_run(packed, target, overwrite=True)
            unpacked = True
        except FileExistsError:  # unpack_run never replaces a folder at or beyond its pack
            unpacked = False
        done.append((target, checkpoint_frames(target), unpacked))
    return done
