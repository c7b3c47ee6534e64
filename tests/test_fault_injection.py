"""Fault injection (issue 16): a run killed at arbitrary moments and resumed ends like one never killed.

``examples/ndi_sac.py`` is SIGKILLed twice, once soon after a checkpoint has been written and once at
a random moment (possibly inside a checkpoint write), and rerun with the same command until it
finishes. Against an uninterrupted run with the same seed: the same frames, the same replay-buffer
size, every logged step exactly once (no row doubled by the resume, none missing), a loadable best
and final policy, and no temporary files left behind.
"""
from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import torch

from torchrl_ndi.envs import POINT_REACH_ID

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["seed=3", "progress=false", "threads=1", "sac.total_frames=1200", "sac.init_random_frames=200",
        "sac.frames_per_batch=50", "sac.hidden_sizes=[32,32]", "sac.batch_size=64", "eval.interval=200",
        "eval.episodes=2", "checkpoint.interval=200", "density.epochs=5", "density.min_updates=0", "density.hidden_sizes=[32,32]",
        "logger.exp_name=faults"]


def _command(log_dir: Path) -> list[str]:
    return [sys.executable, str(ROOT / "examples" / "ndi_sac.py"), f"logger.log_dir={log_dir}", *ARGS]


def _run_dir(log_dir: Path) -> Path:
    return log_dir / "faults" / POINT_REACH_ID / "made_seed3"


def _checkpoint_frames(run_dir: Path) -> int:
    path = run_dir / "checkpoint.pt"
    if not path.exists():
        return 0
    try:
        return int(torch.load(path, weights_only=True)["counters"]["frames"])
    except Exception:  # being replaced right now: the atomic rename has not happened yet
        return 0


def _start(log_dir: Path) -> subprocess.Popen:
    return subprocess.Popen(_command(log_dir), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def _kill(proc: subprocess.Popen) -> None:
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=60)


def _logged_steps(run_dir: Path) -> dict[str, list[int]]:
    scalars = run_dir / "logs" / "scalars"
    return {str(f.relative_to(scalars)): [int(float(line.split(",")[0])) for line in f.read_text().split()]
            for f in sorted(scalars.rglob("*.csv"))}


def test_killed_twice_and_resumed_matches_an_uninterrupted_run(tmp_path):
    clean, faulty = tmp_path / "clean", tmp_path / "faulty"
    subprocess.run(_command(clean), check=True, capture_output=True, timeout=600)

    rng = random.Random(0)
    # kill 1: just after the first checkpoint past 200 frames is in place
    proc = _start(faulty)
    deadline = time.monotonic() + 300
    while _checkpoint_frames(_run_dir(faulty)) < 400 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before it could be killed; raise sac.total_frames"
    _kill(proc)
    # kill 2: at a random moment of the resumed run (inside an update, an evaluation or a checkpoint write)
    proc = _start(faulty)
    deadline = time.monotonic() + 300
    while _checkpoint_frames(_run_dir(faulty)) < 600 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(rng.uniform(0.0, 1.5))
    if proc.poll() is None:
        _kill(proc)
    # resume to the end
    done = subprocess.run(_command(faulty), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert "resumed from" in done.stderr + done.stdout

    a, b = _run_dir(clean), _run_dir(faulty)
    ckpt_a = torch.load(a / "checkpoint.pt", weights_only=True)
    ckpt_b = torch.load(b / "checkpoint.pt", weights_only=True)
    assert ckpt_b["counters"]["frames"] == ckpt_a["counters"]["frames"] == 1200
    assert ckpt_b["objects"]["replay_buffer"]["size"] == ckpt_a["objects"]["replay_buffer"]["size"] == 1200
    steps_a, steps_b = _logged_steps(a), _logged_steps(b)
    assert steps_b.keys() == steps_a.keys()
    for name, steps in steps_b.items():
        assert len(steps) == len(set(steps)), f"{name}: a step logged twice: {steps}"
        assert steps == steps_a[name], f"{name}: {steps} against the uninterrupted run's {steps_a[name]}"
    for name in ("best_policy.pt", "final_policy.pt"):
        assert "actor" in torch.load(b / name, weights_only=True)
    leftovers = [p.name for p in b.rglob("*") if ".tmp" in p.name]
    assert not leftovers, f"temporary files left behind: {leftovers}"
