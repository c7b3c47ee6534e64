"""The run folders of a lock-step run: one per seed, laid out as that seed's own run, and one for the group."""
from __future__ import annotations

import copy
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf

from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.envs import episode_limit
from torchrl_ndi.training.config_checks import check_config
from torchrl_ndi.training.run_folder import RunFolder

__all__ = ["LockstepRunStart", "lockstep_seed_dirs", "register_lockstep_resolver", "start_lockstep_run", "seed_config"]


def _join_seeds(values: Sequence[Any]) -> str:
    return "-".join(str(v) for v in values)


def register_lockstep_resolver() -> None:
    """Registers the ``${join:...}`` OmegaConf resolver that the lock-step configs name their folder with.

    ``lockstep_seeds${join:${lockstep.seeds}}`` becomes ``lockstep_seeds0-1-2`` for seeds
    ``[0, 1, 2]``. A lock-step script calls this before ``@hydra.main`` composes its config;
    calling it again is harmless.

    Examples:
        >>> from omegaconf import OmegaConf
        >>> from torchrl_ndi.training import register_lockstep_resolver
        >>> register_lockstep_resolver()
        >>> OmegaConf.create({"seeds": [0, 1, 2], "dir": "lockstep_seeds${join:${seeds}}"}).dir
        'lockstep_seeds0-1-2'
    """
    OmegaConf.register_new_resolver("join", _join_seeds, replace=True)


def seed_config(config: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """The single-run config of one seed of a lock-step config: ``seed`` set, the ``lockstep`` block dropped.

    It is what a single run of that seed would be given, so the seed's folder holds the same
    ``run_config.json`` and a sweep report reads it as that run.

    Examples:
        >>> from torchrl_ndi.training import seed_config
        >>> seed_config({"seed": 0, "lockstep": {"seeds": [3, 4]}, "sac": {"tau": 0.005}}, 4)
        {'seed': 4, 'sac': {'tau': 0.005}}
    """
    out = copy.deepcopy(dict(config))
    out.pop("lockstep", None)
    out["seed"] = int(seed)
    return out


@dataclass
class LockstepRunStart:
    """What :func:`start_lockstep_run` set up.

    Attributes:
        seeds: the seeds, in the order of the stacked rows.
        dir: the group's folder (its checkpoint and replay buffer).
        folder: its :class:`~torchrl_ndi.training.RunFolder` claim.
        seed_dirs: each seed's run folder, where a single run of that seed would write.
        seed_folders: their claims, each tied to :func:`seed_config` of its seed.
        seed_configs: those configs.
        device: the torch device.
        max_steps: the evaluation episode limit.
    """

    seeds: list[int]
    dir: Path
    folder: RunFolder
    seed_dirs: list[Path]
    seed_folders: list[RunFolder]
    seed_configs: list[dict[str, Any]]
    device: torch.device
    max_steps: int

    def release(self) -> None:
        """Releases every folder claim (the end of the run)."""
        for folder in (*self.seed_folders, self.folder):
            folder.release()


def lockstep_seed_dirs(config: Mapping[str, Any], run_dir: str | os.PathLike) -> list[Path]:
    """The seed folders of the lock-step group at ``run_dir`` under ``config``: beside ``run_dir``, one per
    ``config["lockstep"]["seeds"]``, named by ``config["lockstep"]["seed_dir"]`` (default ``"seed{seed}"``).

    Examples:
        >>> from torchrl_ndi.training import lockstep_seed_dirs
        >>> cfg = {"lockstep": {"seeds": [0, 2], "seed_dir": "made_seed{seed}"}}
        >>> [p.as_posix() for p in lockstep_seed_dirs(cfg, "runs/row/made_lockstep_seeds0-2")]
        ['runs/row/made_seed0', 'runs/row/made_seed2']
    """
    seed_dir = str(config["lockstep"].get("seed_dir", "seed{seed}"))
    if "${" in seed_dir:
        raise ValueError(f"lockstep.seed_dir is not resolved ({seed_dir!r}): pass a resolved config, e.g. "
                         "load_run_config(run_dir, resolve=True) after register_lockstep_resolver().")
    return [Path(run_dir).parent / seed_dir.format(seed=int(seed)) for seed in config["lockstep"]["seeds"]]


def start_lockstep_run(config: Mapping[str, Any], *, run_dir: str | os.PathLike, job_name: str | None = None,
                       overrides: Sequence[str] = ()) -> LockstepRunStart:
    """:func:`~torchrl_ndi.training.start_run` for ``config["lockstep"]["seeds"]`` trained in one process.

    Checks the config (one line and exit status 2 on a bad setting), claims the group folder
    ``run_dir`` under the whole config and, beside it, one folder per seed
    (``config["lockstep"]["seed_dir"]``, default ``"seed{seed}"``, formatted with the seed,
    relative to ``run_dir``'s parent: where the script's single runs go) under that seed's :func:`seed_config`, with that config in its ``.hydra/config.yaml`` (as
    Hydra writes a single run's), so a seed's logs, evaluations and policies sit where its own
    run's would and read as its (:func:`~torchrl_ndi.training.load_policy`); then sets the threads. Torch's global seed is set per seed where
    each seed's networks are built (:class:`~torchrl_ndi.training.LockstepSACAgent`).
    """
    check_config(config, exit_on_error=True)
    seeds = [int(s) for s in config["lockstep"]["seeds"]]
    env = config["env"]
    max_steps = episode_limit(env["name"], env.get("max_episode_steps"))
    allow_change = bool(config.get("checkpoint", {}).get("allow_config_change", False))
    run_dir = Path(run_dir)
    folder = RunFolder.claim(run_dir, config, allow_config_change=allow_change)
    seed_dirs, seed_folders, seed_configs = [], [], []
    try:
        for seed, path in zip(seeds, lockstep_seed_dirs(config, run_dir)):
            cfg = seed_config(config, seed)
            seed_folders.append(RunFolder.claim(path, cfg, allow_config_change=allow_change))
            # the resolved config where Hydra leaves a single run's, for load_policy and the sweep reports
            atomic_write_text(OmegaConf.to_yaml(OmegaConf.create(cfg)), path / ".hydra" / "config.yaml")
            if job_name is not None:
                kept = [o for o in overrides if not o.lstrip("+~").startswith(("lockstep.", "seed=", "hydra."))]
                atomic_write_text(OmegaConf.to_yaml(OmegaConf.create({"hydra": {"job": {"name": job_name}}})),
                                  path / ".hydra" / "hydra.yaml")
                atomic_write_text(OmegaConf.to_yaml(OmegaConf.create([*kept, f"seed={seed}"])),
                                  path / ".hydra" / "overrides.yaml")
            seed_dirs.append(path)
            seed_configs.append(cfg)
    except BaseException:
        for claimed in (*seed_folders, folder):
            claimed.release()
        raise
    if config.get("threads"):
        torch.set_num_threads(config["threads"])
    return LockstepRunStart(seeds=seeds, dir=run_dir, folder=folder, seed_dirs=seed_dirs, seed_folders=seed_folders,
                            seed_configs=seed_configs, device=torch.device(config["device"]), max_steps=max_steps)
