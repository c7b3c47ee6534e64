"""Setting up a training run: resuming from a checkpoint, the logger, the collector."""
from __future__ import annotations

import logging
from pathlib import Path

import torch
from torchrl.collectors import Collector
from torchrl.envs import EnvBase
from torchrl.record.loggers import Logger, get_logger

from torchrl_ndi.agents.tanh_normal_sampler import TanhNormalSampler
from torchrl_ndi.training.checkpoint import Checkpointer

__all__ = ["resume_frames", "make_run_logger", "make_collector"]

log = logging.getLogger(__name__)


def resume_frames(checkpointer: Checkpointer, stateful: dict, *, resume: bool, env: EnvBase, seed: int) -> int:
    """Restores ``stateful`` from the checkpoint when asked and present; returns the frames done.

    A resumed run reseeds its training env with ``seed + frames`` (Gymnasium's RNG state is
    not saved), so it is repeatable but not bitwise equal to an uninterrupted run.
    """
    if not (resume and checkpointer.exists()):
        return 0
    frames = int(checkpointer.restore(stateful)["frames"])
    env.set_seed(int(seed) + frames)
    log.info("resumed from %s at %d frames", checkpointer.path, frames)
    return frames


def make_run_logger(backend: str | None, run_dir: str | Path, hparams: dict) -> Logger | None:
    """TorchRL's logger of the given backend (``csv``, ``tensorboard``, ``wandb``...) in ``run_dir/logs``.

    An empty backend gives ``None`` (no logging).
    """
    if not backend:
        return None
    extra = {"project": "torchrl-ndi"} if backend == "wandb" else {}
    logger = get_logger(backend, logger_name=str(run_dir), experiment_name="logs", **extra)
    logger.log_hparams(hparams)
    return logger


def make_collector(
    env: EnvBase,
    policy,
    *,
    frames_done: int,
    total_frames: int,
    frames_per_batch: int,
    init_random_frames: int,
    device: torch.device | str | None,
    lean_policy: bool = True,
    random_warmup: bool = True,
) -> Collector | list:
    """A TorchRL :class:`~torchrl.collectors.Collector` for the frames still to collect.

    After a resume, only ``total_frames - frames_done`` remain, and the random warm-up is
    shortened by what was already done. Returns an empty list when nothing remains, so
    the training loop simply does not run.

    With ``lean_policy`` (default) a tanh-Gaussian actor collects through
    :class:`~torchrl_ndi.agents.TanhNormalSampler` (the same actions in less than half the
    time per step); any other policy is used as it is. ``lean_policy=False`` always uses ``policy``.

    ``random_warmup=False`` collects the warm-up frames with ``policy`` instead of uniform
    actions: for a pre-trained actor (BC pre-training, the paper's Table 8), whose own data stays
    near the expert's support. The updates still wait ``init_random_frames`` (the caller's
    :class:`~torchrl_ndi.training.UpdateSchedule`).
    """
    if frames_done >= total_frames:
        return []
    if lean_policy:
        try:
            policy = TanhNormalSampler(policy)
        except ValueError:
            pass  # not a make_sac_actor-style actor: collect with it as it is
    return Collector(
        env, policy, frames_per_batch=frames_per_batch, total_frames=total_frames - frames_done,
        init_random_frames=max(0, init_random_frames - frames_done) if random_warmup else 0, device=device,
        auto_register_policy_transforms=False,
    )
