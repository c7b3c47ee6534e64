"""The end of every lock-step iteration: each seed evaluated and logged in its own folder, the group checkpointed."""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import torch

from torchrl_ndi.envs import make_env
from torchrl_ndi.training.checkpoint import Checkpointer
from torchrl_ndi.training.final_evaluation import finish_run
from torchrl_ndi.training.lockstep_agent import LockstepSACAgent
from torchrl_ndi.training.lockstep_run import LockstepRunStart
from torchrl_ndi.training.loop import BestPolicyEvaluator, is_due
from torchrl_ndi.training.run_recorder import RunRecorder
from torchrl_ndi.training.run_setup import make_run_logger

__all__ = ["LockstepRecorder", "seed_evaluators"]


def seed_evaluators(env_id: str, agent: LockstepSACAgent, run: LockstepRunStart, *, episodes: int, select_by: str,
                    imitation_rewards: Sequence | None = None, keep_policies: bool = False,
                    extra_metrics: Sequence | None = None,
                    device: torch.device | str = "cpu") -> list[BestPolicyEvaluator]:
    """One :class:`~torchrl_ndi.training.BestPolicyEvaluator` per seed, as that seed's single run builds it.

    Seed ``s`` is evaluated on its own env seeded ``s + 10000`` with its own agent's actor, and its
    best policy goes to its folder's ``best_policy.pt`` (every evaluated one to ``policies/``
    with ``keep_policies``). ``select_by="imitation"`` needs ``imitation_rewards``, one reward
    transform per seed (the paper's model selection by each seed's own reward). ``extra_metrics``:
    one callable per seed (``BestPolicyEvaluator``'s, e.g. that seed's
    :class:`~torchrl_ndi.metrics.DensitySupportMetrics`), or ``None``.
    """
    rewards = list(imitation_rewards) if imitation_rewards is not None else [None] * agent.num_seeds
    extras = list(extra_metrics) if extra_metrics is not None else [None] * agent.num_seeds
    for name, per_seed in (("imitation_rewards", rewards), ("extra_metrics", extras)):
        if len(per_seed) != agent.num_seeds:
            raise ValueError(f"{name} has {len(per_seed)} entries for {agent.num_seeds} seeds: give one per seed.")
    return [BestPolicyEvaluator(make_env(env_id, device=device, seed=seed + 10_000), seed_agent.actor,
                                episodes=episodes, max_steps=run.max_steps, path=folder / "best_policy.pt",
                                select_by=select_by, imitation_reward=reward,
                                keep_dir=folder / "policies" if keep_policies else None, extra_metrics=extra)
            for seed, seed_agent, folder, reward, extra in zip(agent.seeds, agent.seed_agents, run.seed_dirs, rewards,
                                                               extras)]


class LockstepRecorder:
    """What a lock-step script does after its updates, once per collected batch: a
    :class:`~torchrl_ndi.training.RunRecorder` per seed, and one checkpoint for the group.

    :meth:`record` hands each seed its slice of the iteration's metrics (entries of shape
    ``[K]``) and, when an evaluation is due, first writes the seed's trained state into its own
    agent (:meth:`LockstepSACAgent.sync_seed <torchrl_ndi.training.LockstepSACAgent.sync_seed>`),
    whose actor its evaluator runs; each seed's logger writes to that seed's folder, so its logs
    are those of a run of its own. The group's checkpoint is written when
    ``checkpoint_interval`` frames (per seed) have passed. :meth:`finish` runs every seed's final
    evaluation (:func:`~torchrl_ndi.training.finish_run`) in its folder.

    Keyword Args:
        agent: the lock-step agent.
        run: the run's folders (:func:`~torchrl_ndi.training.start_lockstep_run`).
        evaluators: one :class:`~torchrl_ndi.training.BestPolicyEvaluator` per seed, on that
            seed's agent's actor, writing to that seed's folder.
        logger_backend: TorchRL's logger backend (``csv``, ...; empty for none), one logger per seed.
        checkpointer: the group's :class:`~torchrl_ndi.training.Checkpointer`.
        stateful: what the group's checkpoint saves.
        eval_interval, checkpoint_interval: env frames per seed between evaluations and checkpoints.
        total_frames: env frames per seed of the run.
        frames: frames per seed done when the loop starts (0, or a resumed run's count).
    """

    def __init__(self, *, agent: LockstepSACAgent, run: LockstepRunStart, evaluators: Sequence[BestPolicyEvaluator],
                 logger_backend: str | None, checkpointer: Checkpointer, stateful: dict[str, Any], eval_interval: int,
                 checkpoint_interval: int, total_frames: int, frames: int) -> None:
        if len(evaluators) != agent.num_seeds:
            raise ValueError(f"One evaluator per seed: got {len(evaluators)} for {agent.num_seeds} seeds.")
        self.agent, self.run, self.evaluators = agent, run, list(evaluators)
        self.checkpointer, self.stateful = checkpointer, stateful
        self.eval_interval, self.checkpoint_interval = int(eval_interval), int(checkpoint_interval)
        self.total_frames = int(total_frames)
        loggers = [make_run_logger(logger_backend, folder, config, resume_step=frames or None)
                   for folder, config in zip(run.seed_dirs, run.seed_configs)]  # no step logged twice
        self.recorders = [RunRecorder(evaluator=evaluator, logger=logger, checkpointer=None, stateful={},
                                      eval_interval=eval_interval, checkpoint_interval=checkpoint_interval,
                                      total_frames=total_frames, frames=frames)
                          for evaluator, logger in zip(self.evaluators, loggers)]

    def record(self, frames: int, batch_frames: int, metrics: Mapping[str, torch.Tensor],
               seed_metrics: Sequence[Mapping[str, Any]] | None = None) -> None:
        """Evaluates and logs each seed, then checkpoints the group, when due.

        Args:
            frames: frames per seed so far.
            batch_frames: frames per seed of the last batch.
            metrics: ``{name: tensor of shape [K]}``, logged as ``train/<name>`` per seed.
            seed_metrics: one mapping per seed of further ``{logged name: value}``.
        """
        evaluating = is_due(frames, self.eval_interval, batch_frames, self.total_frames)
        for index, recorder in enumerate(self.recorders):
            if evaluating:
                self.agent.sync_seed(index)  # the seed's own actor now holds its trained parameters
            values = {f"train/{name}": value[index] for name, value in metrics.items()}
            if seed_metrics is not None:
                values.update(seed_metrics[index])
            recorder.record(frames, batch_frames, values)
        if is_due(frames, self.checkpoint_interval, batch_frames, self.total_frames):
            self.checkpointer.save(self.stateful, frames=frames)

    def finish(self, *, env_id: str, frames: int, episodes: int, max_steps: int) -> list[dict]:
        """Every seed's final evaluation, written to its folder's ``final_policy.pt``; returns their metrics."""
        out = []
        for index, (evaluator, folder) in enumerate(zip(self.evaluators, self.run.seed_dirs)):
            actor = self.agent.sync_seed(index).actor
            out.append(finish_run(evaluator.env, actor, env_id=env_id, run_dir=folder, frames=frames,
                                  episodes=episodes, max_steps=max_steps))
        return out
