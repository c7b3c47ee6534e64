"""The end of every training iteration: evaluate when due, log, checkpoint when due."""
from __future__ import annotations

import logging
import time
from typing import Any

from torchrl_ndi.training.checkpoint import Checkpointer
from torchrl_ndi.training.evaluation import EvaluationResult
from torchrl_ndi.training.loop import BestPolicyEvaluator, is_due

__all__ = ["RunRecorder"]

log = logging.getLogger(__name__)


class RunRecorder:
    """What every off-policy script does after its updates, once per collected batch.

    :meth:`record` evaluates the policy when ``eval_interval`` frames have passed (or when
    forced, e.g. by GAIL's saturation stop), logs the iteration's metrics at the frame count
    with the env steps per second since the run (re)started (``train/fps``), and checkpoints
    when ``checkpoint_interval`` frames have passed (or forced), so the scripts keep only what
    differs between the methods: the reward or loss and its updates.

    Keyword Args:
        evaluator: the run's :class:`~torchrl_ndi.training.BestPolicyEvaluator`.
        logger: a TorchRL logger, or ``None`` for none.
        checkpointer: the run's :class:`~torchrl_ndi.training.Checkpointer`; ``None`` when
            something else checkpoints (a lock-step run checkpoints its seeds together).
        stateful: what the checkpoint saves (``{name: object with state_dict}``).
        eval_interval, checkpoint_interval: env frames between evaluations and checkpoints.
        total_frames: the run's budget (the last batch always evaluates and checkpoints).
        frames: frames done when the loop starts (0, or a resumed run's count).
        bar: the progress bar (its postfix shows the last evaluation), or ``None``.

    Examples:
        >>> import tempfile, torch
        >>> from types import SimpleNamespace
        >>> from torchrl_ndi.training import Checkpointer, RunRecorder
        >>> class Evaluator:  # stands for a BestPolicyEvaluator
        ...     best = 1.0
        ...     def evaluate(self, frames):
        ...         return SimpleNamespace(mean_return=1.0, std_return=0.0), {"eval/return": 1.0}
        >>> net = torch.nn.Linear(1, 1)
        >>> rec = RunRecorder(evaluator=Evaluator(), logger=None, checkpointer=Checkpointer(tempfile.mkdtemp() + "/c.pt"),
        ...                   stateful={"net": net}, eval_interval=100, checkpoint_interval=200, total_frames=400, frames=0)
        >>> rec.record(50, 50, {}) is None, rec.record(100, 50, {}).mean_return
        (True, 1.0)
    """

    def __init__(self, *, evaluator: BestPolicyEvaluator, logger, checkpointer: Checkpointer | None, stateful: dict[str, Any],
                 eval_interval: int, checkpoint_interval: int, total_frames: int, frames: int, bar=None) -> None:
        self.evaluator = evaluator
        self.logger = logger
        self.checkpointer = checkpointer
        self.stateful = stateful
        self.eval_interval = int(eval_interval)
        self.checkpoint_interval = int(checkpoint_interval)
        self.total_frames = int(total_frames)
        self.bar = bar
        self._start, self._start_frames = time.perf_counter(), int(frames)

    def fps(self, frames: int) -> float:
        """Env steps per second since the loop (re)started."""
        return (frames - self._start_frames) / max(time.perf_counter() - self._start, 1e-9)

    def record(self, frames: int, batch_frames: int, metrics: dict[str, Any], *,
               force: bool = False) -> EvaluationResult | None:
        """Evaluates when due, logs ``metrics`` (and the evaluation's), checkpoints when due.

        Returns the evaluation's result, or ``None`` when there was none.
        """
        result = None
        if is_due(frames, self.eval_interval, batch_frames, self.total_frames) or force:
            result, eval_metrics = self.evaluator.evaluate(frames)
            metrics.update(eval_metrics)
            imitation = eval_metrics.get("eval/imitation_return")
            if self.bar is not None:
                postfix = {"ret": f"{result.mean_return:.1f}"}
                if imitation is not None:
                    postfix["imit"] = f"{imitation:.1f}"
                self.bar.set_postfix(**postfix)
            log.info("frames %d: eval return %.2f +- %.2f%s (best %.2f), %.1f env steps/s", frames,
                     result.mean_return, result.std_return,
                     "" if imitation is None else f", imitation return {imitation:.2f}", self.evaluator.best,
                     self.fps(frames))
        if self.logger is not None:
            metrics["train/fps"] = self.fps(frames)
            for name, value in metrics.items():
                self.logger.log_scalar(name, float(value), step=frames)
        if self.checkpointer is not None and (
                is_due(frames, self.checkpoint_interval, batch_frames, self.total_frames) or force):
            self.checkpointer.save(self.stateful, frames=frames)
        return result
