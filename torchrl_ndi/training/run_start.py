"""The first step of every example script: checked settings, a claimed run folder, seeds and threads."""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import torch

from torchrl_ndi.envs import episode_limit
from torchrl_ndi.training.config_checks import check_config
from torchrl_ndi.training.run_folder import RunFolder

__all__ = ["RunStart", "start_run"]


@dataclass
class RunStart:
    """What :func:`start_run` set up.

    Attributes:
        dir: the run folder.
        folder: its :class:`~torchrl_ndi.training.RunFolder` claim (release it at the end).
        device: the torch device of ``config["device"]``.
        max_steps: the evaluation episode limit (``env.max_episode_steps``, or the task's registered one).
    """

    dir: Path
    folder: RunFolder
    device: torch.device
    max_steps: int


def start_run(config: Mapping[str, Any], *, run_dir: str | os.PathLike) -> RunStart:
    """Checks ``config``, claims ``run_dir`` for it, seeds torch and sets its threads.

    In order: a bad setting ends the command with one line that names it (exit code 2,
    :func:`~torchrl_ndi.training.check_config`); the run folder is locked and tied to this
    config (:meth:`RunFolder.claim <torchrl_ndi.training.RunFolder.claim>`, honouring
    ``checkpoint.allow_config_change``); ``torch.manual_seed(config["seed"])``; and, when
    ``config["threads"]`` is non-zero, ``torch.set_num_threads``.

    Args:
        config: the resolved config (``OmegaConf.to_container(cfg, resolve=True)``) with ``env``,
            ``seed``, ``device`` and ``threads``.

    Keyword Args:
        run_dir: the run folder (Hydra's ``runtime.output_dir`` in the examples).
    """
    check_config(config, exit_on_error=True)
    env = config["env"]
    max_steps = episode_limit(env["name"], env.get("max_episode_steps"))
    allow_change = bool(config.get("checkpoint", {}).get("allow_config_change", False))
    folder = RunFolder.claim(Path(run_dir), config, allow_config_change=allow_change)
    torch.manual_seed(config["seed"])
    if config.get("threads"):
        torch.set_num_threads(config["threads"])
    return RunStart(dir=Path(run_dir), folder=folder, device=torch.device(config["device"]), max_steps=max_steps)
