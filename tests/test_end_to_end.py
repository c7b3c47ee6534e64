"""End to end: examples/ndi_sac.py learns PointReach from one demonstration, and resumes."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import torch

from torchrl_ndi.envs import POINT_REACH_ID

from conftest import (assert_beats_random, assert_resumed_from_light_copy, assert_training_episodes,
                      point_reach_random_returns, run_scripts)

ROOT = Path(__file__).resolve().parents[1]
SMALL = [
    "density.epochs=100", "density.min_updates=0", "density.lr=1e-3", "density.hidden_sizes=[64,64]",
    "sac.hidden_sizes=[64,64]", "sac.batch_size=128", "sac.init_random_frames=500",
    "progress=false", "logger.backend=csv",
]


def _run(tmp: Path, *overrides: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(ROOT / "examples" / "ndi_sac.py"), f"logger.log_dir={tmp}", *SMALL, *overrides]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def _run_dir(tmp: Path, seed: int, exp: str) -> Path:
    return tmp / exp / POINT_REACH_ID / f"made_seed{seed}"


@pytest.mark.slow
def test_ndi_beats_random_policy_with_margin(tmp_path):
    seeds = [0, 1, 2]
    run_scripts([[sys.executable, str(ROOT / "examples" / "ndi_sac.py"), f"logger.log_dir={tmp_path}", *SMALL,
                  f"seed={seed}", "sac.total_frames=2000", "eval.interval=1000", "eval.episodes=5",
                  "logger.exp_name=learn", "threads=1"] for seed in seeds])
    ndi = [torch.load(_run_dir(tmp_path, seed, "learn") / "final_policy.pt", weights_only=True)["eval_return"]
           for seed in seeds]
    assert_beats_random(ndi, point_reach_random_returns())


def test_example_checkpoints_and_resumes(tmp_path):
    args = ["seed=5", "eval.interval=300", "checkpoint.interval=300", "logger.exp_name=resume",
            "density.epochs=5", "density.min_updates=0", "sac.init_random_frames=200", "sac.frames_per_batch=50"]
    _run(tmp_path, *args, "sac.total_frames=600")
    run_dir = _run_dir(tmp_path, 5, "resume")
    ckpt = torch.load(run_dir / "checkpoint.pt", weights_only=True)
    assert ckpt["counters"]["frames"] == 600
    assert ckpt["objects"]["replay_buffer"]["size"] == 600
    # as if killed at 750 frames, after logging past the checkpoint: those rows must not stay twice
    log_file = run_dir / "logs" / "scalars" / "eval" / "return.csv"
    log_file.write_text(log_file.read_text() + "750,-1.0\n")
    proc = _run(tmp_path, *args, "sac.total_frames=900")
    assert "resumed from" in proc.stderr + proc.stdout
    ckpt = torch.load(run_dir / "checkpoint.pt", weights_only=True)
    assert ckpt["counters"]["frames"] == 900
    assert ckpt["objects"]["replay_buffer"]["size"] == 900
    assert (run_dir / "best_policy.pt").exists() and (run_dir / "density.pt").exists()
    # the CSV log spans both runs: evaluations at 300, 600 and, after the resume, 900 frames
    rows = log_file.read_text().split()
    assert [int(r.split(",")[0]) for r in rows] == [300, 600, 900]
    # every evaluation also logs where the policy sits under the density, a share in [0, 1]
    shares = (run_dir / "logs" / "scalars" / "eval" / "share_above_expert_max.csv").read_text().split()
    assert [int(r.split(",")[0]) for r in shares] == [300, 600, 900]
    assert all(0.0 <= float(r.split(",")[1]) <= 1.0 for r in shares)
    # the training episodes (PointReach: at most 50 steps), one left unfinished at the end of each run
    assert_training_episodes(run_dir, frames=900, max_steps=50, unfinished=2)


@pytest.mark.parametrize("script,extra", [
    ("bc.py", ["bc.hidden_sizes=[32,32]", "bc.epochs=50"]),
    ("gail_sac.py", ["sac.total_frames=400", "sac.init_random_frames=200", "eval.interval=200",
                     "sac.hidden_sizes=[32,32]", "discriminator.hidden_sizes=[32,32]", "sac.batch_size=64",
                     "discriminator.gradient_penalty=10"]),
    ("value_dice.py", ["sac.total_frames=400", "sac.init_random_frames=200", "sac.start_updates_frames=100",
                       "eval.interval=200", "sac.hidden_sizes=[32,32]", "value_dice.nu_hidden_sizes=[32,32]",
                       "sac.batch_size=64", "sac.utd_ratio=1", "bc_pretrain.epochs=5"]),
    ("red_sac.py", ["sac.total_frames=400", "sac.init_random_frames=200", "eval.interval=200",
                    "sac.hidden_sizes=[32,32]", "red.hidden_sizes=[32,32]", "sac.batch_size=64", "red.epochs=20",
                    "bc_pretrain.epochs=5"]),
])
def test_baseline_examples_run_and_write_their_policy(tmp_path, script, extra):
    cmd = [sys.executable, str(ROOT / "examples" / script), f"logger.log_dir={tmp_path}", "progress=false", *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    policies = list(tmp_path.rglob("*_policy.pt"))
    assert policies, "the example wrote no policy"
    saved = torch.load(policies[0], weights_only=True)
    assert torch.isfinite(torch.tensor(saved["eval_return"]))
    if script != "bc.py":  # an off-policy learner logs its training episodes
        assert_training_episodes(policies[0].parent, frames=400, max_steps=50)


def test_reward_options_reach_the_run_and_the_diagnostic_is_written(tmp_path):
    # the paper's literal reward one switch away, the perturbed absorbing reward, expert replay, the occupancy
    # entropy term, the reward check
    _run(tmp_path, "seed=6", "logger.exp_name=options", "density.epochs=5", "density.min_updates=0", "sac.total_frames=300",
         "sac.init_random_frames=200", "eval.interval=300", "reward.shape=log", "reward.absorbing_reward=perturbed",
         "expert_replay.fraction=0.5", "reward.critic=adaptive", "reward.occupancy_entropy=1.0")
    run_dir = _run_dir(tmp_path, 6, "options")
    report = (run_dir / "reward_diagnostic.md").read_text()
    assert "| expert |" in report and "| random policy |" in report
    assert "MI term (lambda_f * r_f" in report.split("- [")[-1]  # the MI table follows the checks
    assert "Occupancy entropy term" in report.split("MI term")[-1]  # and the entropy term's table the MI one
    # the adaptive critic's NWJ bound of the policy's recent transitions is logged, and positive
    bounds = [float(line.split(",")[1]) for line in
              (run_dir / "logs" / "scalars" / "train" / "mi_estimate.csv").read_text().split()[1:]]
    assert bounds and min(bounds) > 0
    assert "a fall is worth less than 90 % of the random policy's steps" in report
    assert (run_dir / "final_policy.pt").exists()
    with pytest.raises(AssertionError, match="absorbing_reward='zero': must be one of off_support"):
        _run(tmp_path, "seed=7", "logger.exp_name=bad", "density.epochs=2", "density.min_updates=0", "sac.total_frames=100",
             "reward.absorbing_reward=zero")


def test_tensorboard_logging_works_and_a_resume_logs_no_step_twice(tmp_path):
    """Issue 17: ``logger.backend=tensorboard`` crashed at start on the nested config."""
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    args = ["seed=8", "logger.exp_name=tb", "logger.backend=tensorboard", "density.epochs=2", "density.min_updates=0",
            "sac.init_random_frames=200", "eval.interval=300", "checkpoint.interval=300", "reward.diagnose=false"]
    _run(tmp_path, *args, "sac.total_frames=300")
    _run(tmp_path, *args, "sac.total_frames=600")
    steps = []
    for events in sorted((_run_dir(tmp_path, 8, "tb") / "logs").glob("events.out.tfevents.*")):
        acc = EventAccumulator(str(events))
        acc.Reload()
        if "eval/return" in acc.Tags()["scalars"]:
            steps += [e.step for e in acc.Scalars("eval/return")]
    assert sorted(steps) == [300, 600]


def test_a_run_packed_without_its_replay_buffer_resumes_and_refills_it_first(tmp_path):
    # a long run kept in a repository between sessions: its folder without the replay buffer (issue 15)
    from torchrl_ndi.training import checkpoint_frames, pack_run, unpack_run

    args = ["seed=8", "eval.interval=300", "checkpoint.interval=300", "logger.exp_name=light", "density.epochs=5",
            "density.min_updates=0", "sac.init_random_frames=200", "sac.frames_per_batch=50"]
    _run(tmp_path / "runs", *args, "sac.total_frames=600")
    run_dir = _run_dir(tmp_path / "runs", 8, "light")
    full = torch.load(run_dir / "checkpoint.pt", weights_only=True)
    packed = pack_run(run_dir, tmp_path / "repo" / "light")
    assert not (packed / "replay_buffer").exists() and not (packed / ".lock").exists()
    light = torch.load(packed / "checkpoint.pt", weights_only=True)
    assert "replay_buffer" not in light["objects"] and set(light["objects"]) == set(full["objects"]) - {"replay_buffer"}
    assert (packed / "density.pt").exists() and (packed / "best_policy.pt").exists()
    with pytest.raises(FileExistsError, match="already has a checkpoint at 600 frames"):
        unpack_run(packed, run_dir, overwrite=True)  # never over the run's own progress
    (tmp_path / "runs").rename(tmp_path / "gone")  # the machine's disk did not last
    unpack_run(packed, run_dir)
    assert checkpoint_frames(run_dir) == 600
    proc = _run(tmp_path / "runs", *args, "sac.total_frames=900")
    assert "has no ['replay_buffer']: left as they are" in proc.stderr + proc.stdout
    # no update before the refill's 200 frames, then the restored networks trained on
    assert_resumed_from_light_copy(run_dir, full, frames=900, resumed_at=600, refill=200, eval_steps=[300, 600, 900])
