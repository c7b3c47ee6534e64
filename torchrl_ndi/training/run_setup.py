"""Setting up a training run: resuming from a checkpoint, the logger, the collector."""
from __future__ import annotations

import logging
from collections.abc import Collection
from pathlib import Path

import torch
from torchrl.collectors import Collector
from torchrl.envs import EnvBase
from torchrl.record.loggers import Logger, get_logger

from torchrl_ndi.nn.tanh_normal_sampler import TanhNormalSampler
from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.envs import make_lockstep_env
from torchrl_ndi.training.checkpoint import Checkpointer
from torchrl_ndi.training.run_folder import flatten_config

__all__ = ["resume_frames", "resume_lockstep_frames", "learning_starts", "make_run_logger", "make_collector", "make_lockstep_collector", "cut_csv_logs"]

log = logging.getLogger(__name__)


def resume_frames(checkpointer: Checkpointer, stateful: dict, *, resume: bool, env: EnvBase, seed: int,
                  optional: Collection[str] = ()) -> int:
    """Restores ``stateful`` from the checkpoint when asked and present; returns the frames done.

    A resumed run reseeds its training env with ``seed + frames`` (Gymnasium's RNG state is
    not saved), so it is repeatable but not bitwise equal to an uninterrupted run. Names in
    ``optional`` may be missing from the checkpoint and keep their state: a light checkpoint
    (:func:`~torchrl_ndi.training.pack_run`) has no ``"replay_buffer"``, which the caller then refills.
    """
    if not (resume and checkpointer.exists()):
        return 0
    frames = int(checkpointer.restore(stateful, optional=frozenset(optional))["frames"])
    env.set_seed(int(seed) + frames)
    log.info("resumed from %s at %d frames", checkpointer.path, frames)
    return frames


def resume_lockstep_frames(checkpointer: Checkpointer, stateful: dict, *, resume: bool,
                           optional: Collection[str] = ()) -> int:
    """:func:`resume_frames` for a lock-step group: restores ``stateful`` when asked and a checkpoint
    exists; returns the frames per seed done. The env copies are seeded afterwards, with
    ``seed + frames`` each (:func:`make_lockstep_collector`). Names in ``optional`` may be missing
    from the checkpoint, as for :func:`resume_frames` (a light copy's ``"replay_buffer"``)."""
    if not (resume and checkpointer.exists()):
        return 0
    frames = int(checkpointer.restore(stateful, optional=frozenset(optional))["frames"])
    log.info("resumed the lock-step seeds from %s at %d frames each", checkpointer.path, frames)
    return frames


def learning_starts(frames: int, buffered: int, *, init_random_frames: int) -> int:
    """The frame count from which a run's updates start (``UpdateSchedule(init_random_frames=...)``).

    A fresh run, or one resumed with its replay buffer, starts at ``init_random_frames``. One resumed
    at ``frames > 0`` with an empty buffer (a light copy, :func:`~torchrl_ndi.training.pack_run`)
    first collects ``init_random_frames`` more with its restored policy, so no update samples from an
    empty or tiny buffer.

    Examples:
        >>> from torchrl_ndi.training import learning_starts
        >>> learning_starts(0, 0, init_random_frames=1000), learning_starts(50_000, 0, init_random_frames=1000)
        (1000, 51000)
    """
    if frames < 0 or buffered < 0 or init_random_frames < 0:
        raise ValueError(f"frames, buffered and init_random_frames must be >= 0, got {frames}, {buffered}, "
                         f"{init_random_frames}.")
    return frames + init_random_frames if frames > 0 and buffered == 0 else init_random_frames


def cut_csv_logs(log_dir: str | Path, *, resume_step: int | None) -> int:
    """Drops the rows of every CSV scalar log under ``log_dir`` logged after ``resume_step``.

    A run killed after its last checkpoint has logged steps it will log again once resumed;
    without the cut they appear twice (issue 16: an evaluation at 2500 frames with two values).
    ``resume_step=None`` (a run starting from scratch) empties the logs. Each file is rewritten
    atomically. Returns the number of rows dropped.
    """
    dropped = 0
    for path in sorted(Path(log_dir).rglob("*.csv")):
        lines = path.read_text().splitlines()
        keep = []
        for line in lines:
            try:
                step = float(line.split(",", 1)[0])
            except ValueError:
                keep.append(line)  # a header or a foreign line: not ours to judge
                continue
            if resume_step is not None and step <= resume_step:
                keep.append(line)
        if len(keep) != len(lines):
            dropped += len(lines) - len(keep)
            atomic_write_text("".join(f"{line}\n" for line in keep), path)
    if dropped:
        log.info("cut %d log rows after step %s in %s", dropped, resume_step, log_dir)
    return dropped


def make_run_logger(backend: str | None, run_dir: str | Path, hparams: dict, *,
                    resume_step: int | None = None) -> Logger | None:
    """TorchRL's logger of the given backend (``csv``, ``tensorboard``, ``wandb``...) in ``run_dir/logs``.

    The logs are first cut back to ``resume_step``, the step the run resumes from (``None``: a
    run from scratch, whose old rows are all dropped), so no step is logged twice: CSV files are
    rewritten (:func:`cut_csv_logs`), TensorBoard gets ``purge_step``. An empty backend gives
    ``None`` (no logging).
    """
    if not backend:
        return None
    logs = Path(run_dir) / "logs"
    if backend == "csv" and logs.exists():
        cut_csv_logs(logs, resume_step=resume_step)
    extra = {"project": "torchrl-ndi"} if backend == "wandb" else {}
    logger = get_logger(backend, logger_name=str(run_dir), experiment_name="logs", **extra)
    if backend == "tensorboard":
        from torch.utils.tensorboard import SummaryWriter

        log_dir = logger.experiment.log_dir
        logger.experiment.close()
        logger.experiment = SummaryWriter(log_dir=log_dir, purge_step=(resume_step or 0) + 1)
    if backend == "tensorboard":  # add_hparams takes flat scalars only (issue 17: nested configs crashed it)
        hparams = {k: v if isinstance(v, (int, float, str, bool)) else str(v)
                   for k, v in flatten_config(hparams).items()}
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


def make_lockstep_collector(env_id: str, policy, *, seeds: list[int], frames_done: int, total_frames: int,
                            frames_per_batch: int, device: torch.device | str | None) -> Collector | list:
    """:func:`make_collector` for a lock-step run: ``K`` seeded copies of ``env_id``, ``frames_per_batch`` per seed.

    Copy ``k`` is seeded ``seeds[k] + frames_done`` (a resumed run reseeds as single runs do,
    :func:`resume_frames`); batches come as ``[K, frames_per_batch]``, seed ``k``'s in row ``k``.
    ``policy`` is a :class:`~torchrl_ndi.agents.LockstepActor`, which draws the warm-up's uniform
    actions itself (per seed), so the collector has no random frames of its own. Counts are per
    seed; an empty list when nothing remains.
    """
    if frames_done >= total_frames:
        return []
    k = len(seeds)
    env = make_lockstep_env(env_id, seeds=[seed + frames_done for seed in seeds], device=device)
    return Collector(env, policy, frames_per_batch=k * frames_per_batch, total_frames=k * (total_frames - frames_done),
                     device=device, auto_register_policy_transforms=False)
