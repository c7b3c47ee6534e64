from __future__ import annotations

import os
import subprocess
from concurrent.futures import ThreadPoolExecutor

import pytest
import torch
from tensordict import TensorDict


@pytest.fixture(autouse=True)
def _seed():
    torch.manual_seed(0)


def make_batch(n: int, obs_dim: int = 3, act_dim: int = 2, *, terminated=None) -> TensorDict:
    """A flat batch of transitions in TorchRL's layout."""
    term = torch.zeros(n, 1, dtype=torch.bool) if terminated is None else terminated.reshape(n, 1)
    return TensorDict(
        observation=torch.randn(n, obs_dim),
        action=torch.rand(n, act_dim) * 2 - 1,
        next=TensorDict(
            observation=torch.randn(n, obs_dim),
            reward=torch.zeros(n, 1),
            terminated=term,
            truncated=torch.zeros(n, 1, dtype=torch.bool),
            done=term.clone(),
            batch_size=[n],
        ),
        batch_size=[n],
    )


def point_reach_random_returns(episodes: int = 20) -> list[float]:
    """Returns of the uniform random policy on PointReach (about -72), the learning tests' reference."""
    from torchrl_ndi.envs import POINT_REACH_ID, make_env

    env = make_env(POINT_REACH_ID, seed=123)
    return [env.rollout(50).get(("next", "reward")).sum().item() for _ in range(episodes)]


def assert_beats_random(returns: list[float], random_returns: list[float], *, p_value: float = 1e-3) -> None:
    """Every seed beats the best random episode, the seed mean is 3 random stds above the random
    mean, and the difference is significant (one-sided Welch's t-test, p < ``p_value``)."""
    from scipy import stats

    got, rand = torch.tensor(returns), torch.tensor(random_returns)
    assert got.min() > rand.max(), (returns, random_returns)
    assert got.mean() > rand.mean() + 3 * rand.std(), (returns, random_returns)
    assert stats.ttest_ind(returns, random_returns, equal_var=False, alternative="greater").pvalue < p_value


def run_scripts(commands: list[list[str]], *, timeout: float = 900) -> list[subprocess.CompletedProcess]:
    """Runs example-script commands (one per seed), as many at a time as there are cores, and
    fails with the stderr tail of the first that fails. Pass ``threads=1`` in each command."""
    def run(cmd):
        return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)

    with ThreadPoolExecutor(max_workers=max(1, min(len(commands), os.cpu_count() or 1))) as pool:
        procs = list(pool.map(run, commands))
    for proc in procs:
        assert proc.returncode == 0, proc.stderr[-3000:]
    return procs


def assert_training_episodes(run_dir, *, frames: int, max_steps: int, unfinished: int = 1) -> None:
    """A run folder's ``train/episode_*`` logs: each episode 1 to ``max_steps`` long, and together every collected
    frame but those of the ``unfinished`` episodes (one per run and resume) cut off at a run's end."""
    scalars = run_dir / "logs" / "scalars" / "train"

    def read(name):
        return {int(r.split(",")[0]): float(r.split(",")[1]) for r in (scalars / f"{name}.csv").read_text().split()}

    lengths, counts, returns = read("episode_length"), read("episodes"), read("episode_return")
    assert lengths and lengths.keys() == counts.keys() == returns.keys()
    assert all(1 <= v <= max_steps for v in lengths.values()), lengths
    counted = sum(lengths[step] * counts[step] for step in lengths)
    assert frames - unfinished * max_steps <= counted <= frames, (counted, frames)


def assert_resumed_from_light_copy(run_dir, full: dict, *, frames: int, resumed_at: int, refill: int,
                                   eval_steps: list[int]) -> None:
    """A run resumed at ``resumed_at`` from a light copy (no replay buffer) went on to ``frames``: its buffer holds
    only what the restored policy collected after the resume, it made no update during the ``refill`` frames, and
    its networks trained on from ``full`` (its checkpoint before packing), not from a new start."""
    from pathlib import Path

    run_dir = Path(run_dir)
    ckpt = torch.load(run_dir / "checkpoint.pt", weights_only=True)
    assert ckpt["counters"]["frames"] == frames and ckpt["objects"]["replay_buffer"]["size"] == frames - resumed_at
    rows = (run_dir / "logs" / "scalars" / "eval" / "return.csv").read_text().split()
    assert [int(r.split(",")[0]) for r in rows] == eval_steps
    # the actor's loss is logged again only once the refill is collected
    steps = [int(float(r.split(",")[0])) for r in
             (run_dir / "logs" / "scalars" / "train" / "loss_actor.csv").read_text().split()]
    assert max(s for s in steps if s <= resumed_at) == resumed_at
    assert min(s for s in steps if s > resumed_at) == resumed_at + refill
    # the networks moved, by far less than the distance to a fresh initialisation (about sqrt(2) times their norm)
    keys = [k for k, v in full["objects"]["loss"].items() if v.is_floating_point() and v.dim() == 2]
    before = torch.cat([full["objects"]["loss"][k].flatten() for k in keys])
    after = torch.cat([ckpt["objects"]["loss"][k].flatten() for k in keys])
    assert 0 < (after - before).norm() < 0.3 * before.norm()
