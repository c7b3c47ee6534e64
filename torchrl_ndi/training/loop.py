"""Small pieces of the off-policy training loop that every example shares.

They keep the loop of each example visible (collect, store, update, evaluate, save) while
the bookkeeping lives here once: how many updates a batch of frames owes, when an
evaluation or a checkpoint is due, and which policy is the best so far.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

import torch
from torchrl.envs import EnvBase

from torchrl_ndi.atomic_io import atomic_torch_save
from torchrl_ndi.training.evaluation import EvaluationResult, evaluate_policy

__all__ = ["UpdateSchedule", "BestPolicyEvaluator", "is_due"]


def is_due(frames: int, interval: int, batch_frames: int, total_frames: int) -> bool:
    """``True`` when the last ``batch_frames`` crossed a multiple of ``interval``, or at the end."""
    return frames % interval < batch_frames or frames >= total_frames


class UpdateSchedule:
    """Counts gradient updates owed: ``utd_ratio`` per env frame once ``init_random_frames`` are in.

    Fractional ratios carry over between batches (``utd_ratio=0.5`` gives one update every
    other frame).

    Examples:
        >>> s = UpdateSchedule(utd_ratio=0.5, init_random_frames=100)
        >>> s.updates(frames=50, new_frames=50), s.updates(frames=150, new_frames=100)
        (0, 50)
    """

    def __init__(self, *, utd_ratio: float, init_random_frames: int) -> None:
        if utd_ratio <= 0:
            raise ValueError(f"utd_ratio must be > 0, got {utd_ratio}.")
        self.utd_ratio = float(utd_ratio)
        self.init_random_frames = int(init_random_frames)
        self._owed = 0.0

    def updates(self, *, frames: int, new_frames: int) -> int:
        """Updates to run now, after ``new_frames`` brought the total to ``frames``."""
        if frames < self.init_random_frames:
            return 0
        self._owed += new_frames * self.utd_ratio
        n = int(self._owed)
        self._owed -= n
        return n


class BestPolicyEvaluator:
    """Deterministic evaluation on the true env reward, keeping the best policy on disk.

    ``select_by="imitation"`` keeps the policy with the best return under the imitation
    reward (NDI's model selection, Kim et al. 2021, appendix B: "the imitator with the best
    augmented reward"); ``select_by="return"`` keeps the best true return (experts).

    Args:
        env: the evaluation env.
        actor: the policy.

    Keyword Args:
        episodes: episodes per evaluation.
        max_steps: step limit per episode.
        path: where the best policy is written (atomically).
        select_by: ``"imitation"`` or ``"return"``.
        imitation_reward: the reward transform scoring episodes (needed for ``"imitation"``).
        keep_dir: where every evaluated policy is also written, as ``policy_<frames, 9 digits>.pt`` in the
            same format as ``path`` (``None``, the default, keeps only the best). Kept policies
            can be re-scored later on held-out episodes (:func:`~torchrl_ndi.training.score_policies`),
            which is fairer than the best-so-far pick: a noisy evaluation that happens to run
            high wins that pick by chance.
        extra_metrics: optional callable of the :class:`~torchrl_ndi.training.EvaluationResult`
            returning more metrics to log with the evaluation's (e.g.
            :class:`~torchrl_ndi.metrics.DensitySupportMetrics`: where the policy sits under the
            density). It may not replace the evaluation's own metrics.
    """

    def __init__(
        self,
        env: EnvBase,
        actor,
        *,
        episodes: int,
        max_steps: int,
        path: str | os.PathLike,
        select_by: str = "return",
        imitation_reward=None,
        keep_dir: str | os.PathLike | None = None,
        extra_metrics: Callable[[EvaluationResult], dict[str, float]] | None = None,
    ) -> None:
        if select_by not in ("imitation", "return"):
            raise ValueError(f"select_by must be 'imitation' or 'return', got {select_by!r}.")
        if select_by == "imitation" and imitation_reward is None:
            raise ValueError("select_by='imitation' needs the imitation_reward transform.")
        self.env, self.actor = env, actor
        self.episodes, self.max_steps = int(episodes), int(max_steps)
        self.path = Path(path)
        self.select_by = select_by
        self.imitation_reward = imitation_reward
        self.keep_dir = None if keep_dir is None else Path(keep_dir)
        if extra_metrics is not None and not callable(extra_metrics):
            raise TypeError(f"extra_metrics must be callable (EvaluationResult -> dict), got {type(extra_metrics).__name__}.")
        self.extra_metrics = extra_metrics
        self.best = -float("inf")

    def evaluate(self, frames: int) -> tuple[EvaluationResult, dict[str, float]]:
        """Runs an evaluation, saves the policy if it is the best so far, returns the metrics."""
        result = evaluate_policy(self.env, self.actor, num_episodes=self.episodes, max_steps=self.max_steps,
                                 imitation_reward=self.imitation_reward)
        metrics = {"eval/return": result.mean_return, "eval/return_std": result.std_return,
                   "eval/episode_length": result.lengths.float().mean().item()}
        if result.imitation_returns is not None:
            metrics["eval/imitation_return"] = result.imitation_returns.mean().item()
        if self.extra_metrics is not None:
            extra = dict(self.extra_metrics(result))
            clash = sorted(set(extra) & set(metrics))
            if clash:
                raise ValueError(f"extra_metrics returned {clash}, which the evaluation writes itself: rename them.")
            metrics.update(extra)
        score = metrics["eval/imitation_return"] if self.select_by == "imitation" else result.mean_return
        record = {"actor": self.actor.state_dict(), "frames": frames, "eval_return": result.mean_return,
                  "score": score, "select_by": self.select_by}
        if self.keep_dir is not None:
            self.keep_dir.mkdir(parents=True, exist_ok=True)
            atomic_torch_save(record, self.keep_dir / f"policy_{frames:09d}.pt")
        if score > self.best:
            self.best = score
            atomic_torch_save(record, self.path)
        return result, metrics

    def state_dict(self) -> dict:
        return {"best": torch.tensor(self.best)}

    def load_state_dict(self, state: dict) -> None:
        """Restores the best score: the checkpoint's, or the saved best policy's if that is higher.

        A run killed after writing a new best policy but before its next checkpoint leaves
        ``path`` better than the checkpoint knows (issue 16: a -111.9 policy on disk, -146.2 in
        the checkpoint); taking the file's score keeps a resumed run from overwriting it with a
        worse one.
        """
        self.best = float(state["best"])
        if self.path.is_file():
            try:
                saved = torch.load(self.path, map_location="cpu", weights_only=True)
                on_disk = float(saved["score"]) if saved.get("select_by") == self.select_by else None
            except Exception:  # an unreadable best-policy file is simply replaced by the next best
                on_disk = None
            if on_disk is not None and on_disk > self.best:
                self.best = on_disk
