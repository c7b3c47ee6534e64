"""Re-scoring saved policies on held-out episodes, to pick one without the best-so-far bias.

A training run that keeps "the best evaluation so far" picks, among many noisy evaluations,
the one that happened to run highest: the kept policy's own score overstates it. Scoring
every kept policy again, on the same fresh episodes for all (same env seed), and reporting
the winner on a third set of episodes (the exporter's) separates choosing from measuring.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable

import torch
from torchrl.envs import EnvBase

from torchrl_ndi.training.evaluation import EvaluationResult, evaluate_policy

__all__ = ["PolicyScore", "score_policies"]


@dataclass(frozen=True)
class PolicyScore:
    """One saved policy and its score on the held-out episodes.

    Attributes:
        path: the policy file (``BestPolicyEvaluator``'s format).
        frames: training frames when it was saved.
        training_return: the return its training evaluation measured.
        result: its held-out evaluation.
        max_steps: the step limit of the held-out episodes.
    """

    path: Path
    frames: int
    training_return: float
    result: EvaluationResult
    max_steps: int

    @property
    def full_episodes(self) -> int:
        """Held-out episodes that ran to the step limit (did not terminate early)."""
        return int((self.result.lengths == self.max_steps).sum())


def _load_policy_file(path: Path) -> dict:
    try:
        record = torch.load(path, weights_only=True)
    except Exception as err:  # noqa: BLE001 - the file is unreadable, whatever torch raised
        raise ValueError(f"{path}: not a readable policy file ({type(err).__name__}: {err}).") from err
    needed = {"actor", "frames", "eval_return"}
    missing = needed - set(record) if isinstance(record, dict) else needed
    if missing:
        raise ValueError(f"{path}: not a policy file of BestPolicyEvaluator (missing {sorted(missing)}); "
                         "pass files written by train_expert.py (best_policy.pt or policies/policy_*.pt).")
    return record


def score_policies(
    env: EnvBase,
    actor,
    paths: Iterable[str | os.PathLike],
    *,
    seed: int,
    episodes: int,
    max_steps: int,
    min_frames: int = 0,
) -> list[PolicyScore]:
    """Scores each saved policy on the same ``episodes`` held-out episodes.

    The env is re-seeded with ``seed`` before each policy, so every policy meets the same
    initial states: the comparison is paired, and its noise is the policies' own.

    Args:
        env: the evaluation env (its seed is set here).
        actor: a TorchRL actor of the policies' architecture; its weights are overwritten.
        paths: policy files in ``BestPolicyEvaluator``'s format (``actor``, ``frames``, ...).

    Keyword Args:
        seed: env seed of the held-out episodes; keep it apart from the training evaluation's
            and from the exporter's episodes.
        episodes: held-out episodes per policy.
        max_steps: step limit per episode.
        min_frames: policies saved before this many training frames are skipped.

    Returns:
        One :class:`PolicyScore` per file scored, in the order given.

    Raises:
        ValueError: no policy file from ``min_frames`` on, or a file that is not a policy file
            (named in the message).

    Examples:
        >>> import tempfile, pathlib, torch
        >>> from torchrl_ndi.agents import make_sac_actor
        >>> from torchrl_ndi.envs import POINT_REACH_ID, make_env
        >>> env = make_env(POINT_REACH_ID)
        >>> actor = make_sac_actor(env.observation_spec["observation"], env.action_spec, hidden_sizes=(16,))
        >>> path = pathlib.Path(tempfile.mkdtemp()) / "policy_000001000.pt"
        >>> torch.save({"actor": actor.state_dict(), "frames": 1000, "eval_return": 0.0}, path)
        >>> [s] = score_policies(env, actor, [path], seed=7, episodes=2, max_steps=20)
        >>> s.frames, s.result.returns.shape
        (1000, torch.Size([2]))

    Reference:
        Kim et al., "Imitation with Neural Density Models", NeurIPS 2021 (the experts whose
        demonstrations NDI imitates).
    """
    scores = []
    for path in map(Path, paths):
        record = _load_policy_file(path)
        if record["frames"] < min_frames:
            continue
        actor.load_state_dict(record["actor"])
        env.set_seed(int(seed))
        result = evaluate_policy(env, actor, num_episodes=episodes, max_steps=max_steps)
        scores.append(PolicyScore(path=path, frames=int(record["frames"]),
                                  training_return=float(record["eval_return"]), result=result, max_steps=int(max_steps)))
    if not scores:
        raise ValueError(f"score_policies got no policy files saved from {min_frames} frames on; check the glob "
                         "(e.g. policies/policy_*.pt), min_frames, and that the run was made with "
                         "eval.keep_policies=true.")
    return scores
