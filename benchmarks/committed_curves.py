"""Copies of run folders' logged scalars inside a results folder, so a report outlives its runs.

Long runs live outside the repository (``/root/...``), and that folder is gone by the next
session. A benchmark's ``report`` therefore copies the scalars it reads into
``<results>/curves/<run name>/`` and builds its tables from those copies only, so runs of
earlier sessions stay in the table beside the ones just finished.
"""
from __future__ import annotations

import shutil
from pathlib import Path

from torchrl_ndi.sweeps.report import read_scalar_csv

SCALARS = Path("logs") / "scalars"


def read_curve(folder: Path, name: str) -> dict[int, float]:
    """``{step: value}`` of one scalar copied into a results folder (``folder/<name>``)."""
    return dict(zip(*read_scalar_csv(folder / name)))


def copy_run_curves(run: Path, dest: Path, scalars: tuple[str, ...], extra_files: tuple[str, ...] = ()) -> bool:
    """Copy ``run/logs/scalars/<name>`` for each of ``scalars`` (and ``run/<file>`` for each of
    ``extra_files``) into ``dest``, keeping the relative names; returns whether the first scalar
    (the one a run is listed by) existed."""
    copied = False
    for i, name in enumerate(scalars):
        src = run / SCALARS / name
        if src.exists():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dest / name)
            copied = copied or i == 0
    for name in extra_files:
        if (run / name).exists():
            dest.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(run / name, dest / Path(name).name)
    return copied
