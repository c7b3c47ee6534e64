"""examples/train_expert_lockstep.py: K seeds in one process, each seed's folder laid out as its own run."""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from torchrl_ndi.envs import POINT_REACH_ID
from torchrl_ndi.sweeps.report import collect_runs
from torchrl_ndi.training import load_policy

from conftest import assert_beats_random, assert_training_episodes, point_reach_random_returns

ROOT = Path(__file__).resolve().parents[1]
SMALL = ["env=point_reach", "sac.hidden_sizes=[64,64]", "sac.batch_size=128", "sac.frames_per_batch=50",
         "progress=false", "logger.backend=csv", "threads=1"]


def _run(tmp: Path, *overrides: str, check: bool = True) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(ROOT / "examples" / "train_expert_lockstep.py"), f"logger.log_dir={tmp}", *SMALL,
           *overrides]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    if check:
        assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def test_each_seed_gets_its_own_run_folder_and_the_group_resumes(tmp_path):
    args = ["lockstep.seeds=[3,8]", "sac.init_random_frames=200", "eval.interval=300", "checkpoint.interval=300",
            "logger.exp_name=ls"]
    _run(tmp_path, *args, "sac.total_frames=600")
    task = tmp_path / "ls" / POINT_REACH_ID
    group = task / "lockstep_seeds3-8"
    ckpt = torch.load(group / "checkpoint.pt", weights_only=False)
    assert ckpt["counters"]["frames"] == 600  # per seed
    assert ckpt["objects"]["replay_buffer"]["size"] == 1200  # both seeds' rows
    for seed in (3, 8):
        folder = task / f"seed{seed}"
        config = json.loads((folder / "run_config.json").read_text())
        assert config["config"]["seed"] == seed and "lockstep" not in config["config"]
        assert (folder / "best_policy.pt").exists() and (folder / "final_policy.pt").exists()
    proc = _run(tmp_path, *args, "sac.total_frames=900")
    assert "resumed the lock-step seeds" in proc.stderr + proc.stdout
    finals = []
    for seed in (3, 8):
        folder = task / f"seed{seed}"
        rows = (folder / "logs" / "scalars" / "eval" / "return.csv").read_text().split()
        assert [int(r.split(",")[0]) for r in rows] == [300, 600, 900]
        final = torch.load(folder / "final_policy.pt", weights_only=True)
        assert final["frames"] == 900
        finals.append(final["eval_return"])
        # the seed's best policy loads as any single run's does
        actor, record, env_id = load_policy(folder)
        assert env_id == POINT_REACH_ID and record["frames"] in (300, 600, 900)
        assert_training_episodes(folder, frames=900, max_steps=50, unfinished=2)  # the seed's episodes, resumed
    assert finals[0] != finals[1]  # two seeds, two different policies
    # a sweep report of the log folder reads the seeds as two train_expert.py runs
    records = collect_runs(tmp_path)
    assert sorted((r.spec.method, r.spec.seed, r.status) for r in records) == [("sac", 3, "done"), ("sac", 8, "done")]
    assert all(r.steps == [300, 600, 900] for r in records)


def test_bad_lockstep_seeds_end_with_one_line(tmp_path):
    proc = _run(tmp_path, "lockstep.seeds=[1,1]", check=False)
    assert proc.returncode == 2
    assert "lockstep.seeds=[1, 1]: must be a non-empty list of distinct integers" in proc.stderr


@pytest.mark.slow
def test_lockstep_seeds_each_beat_the_random_policy_with_margin(tmp_path):
    _run(tmp_path, "lockstep.seeds=[0,1,2]", "sac.total_frames=3000", "sac.init_random_frames=500",
         "eval.interval=1000", "checkpoint.interval=3000", "logger.exp_name=learn")
    returns = [torch.load(tmp_path / "learn" / POINT_REACH_ID / f"seed{s}" / "final_policy.pt",
                          weights_only=True)["eval_return"] for s in (0, 1, 2)]
    assert_beats_random(returns, point_reach_random_returns())


NDI_SMALL = ["density.epochs=100", "density.min_updates=0", "density.lr=1e-3", "density.hidden_sizes=[64,64]", "sac.hidden_sizes=[64,64]",
             "sac.batch_size=128", "sac.init_random_frames=500", "progress=false", "logger.backend=csv", "threads=1"]


def _run_ndi(tmp: Path, *overrides: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(ROOT / "examples" / "ndi_sac_lockstep.py"), f"logger.log_dir={tmp}", *NDI_SMALL,
           *overrides]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def test_ndi_lockstep_seeds_have_their_own_density_reward_and_folder(tmp_path):
    _run_ndi(tmp_path, "lockstep.seeds=[0,1]", "sac.total_frames=600", "sac.init_random_frames=200",
             "eval.interval=300", "checkpoint.interval=300", "density.epochs=5", "density.min_updates=0", "logger.exp_name=ls",
             "expert_replay.fraction=0.5")  # each seed's batches half its own demonstrations
    task = tmp_path / "ls" / POINT_REACH_ID
    assert (task / "made_lockstep_seeds0-1" / "checkpoint.pt").exists()
    densities = []
    for seed in (0, 1):
        folder = task / f"made_seed{seed}"
        for name in ("density.pt", "reward_diagnostic.md", "best_policy.pt", "final_policy.pt"):
            assert (folder / name).exists(), (folder, name)
        for metric in ("imitation_return", "log_q_z_tail"):  # the seed's own density monitor, as a single run's
            rows = (folder / "logs" / "scalars" / "eval" / f"{metric}.csv").read_text().split()
            assert [int(r.split(",")[0]) for r in rows] == [300, 600]
        assert_training_episodes(folder, frames=600, max_steps=50)  # the seed's own collected episodes
        densities.append(torch.load(folder / "density.pt", weights_only=False))
    # two seeds, two demonstrations subsets and fits: the density models differ
    first, second = (d["state_dict"] for d in densities)
    assert any(not torch.equal(first[key], second[key]) for key in first)


def test_an_ndi_lockstep_group_packed_without_its_buffer_resumes_with_its_seeds_folders(tmp_path):
    # a lock-step group kept in a repository between sessions: its folder without the replay buffer, and its
    # seeds' folders (logs, densities, best policies) with it (benchmarks/ndi_hopper.py pack)
    from torchrl_ndi.training import (checkpoint_frames, load_run_config, lockstep_seed_dirs, pack_run,
                                      register_lockstep_resolver, unpack_run)

    args = ["lockstep.seeds=[0,1]", "sac.init_random_frames=200", "eval.interval=300", "checkpoint.interval=300",
            "density.epochs=5", "density.min_updates=0", "logger.exp_name=light"]
    _run_ndi(tmp_path / "runs", *args, "sac.total_frames=600")
    group = tmp_path / "runs" / "light" / POINT_REACH_ID / "made_lockstep_seeds0-1"
    with pytest.raises(ValueError, match="resolve=True"):
        lockstep_seed_dirs(load_run_config(group), group)  # "${density.model}_seed{seed}" unresolved
    register_lockstep_resolver()
    members = lockstep_seed_dirs(load_run_config(group, resolve=True), group)
    assert [m.name for m in members] == ["made_seed0", "made_seed1"] and all(m.is_dir() for m in members)
    shutil.copytree(group, group.parent / "copy", ignore=shutil.ignore_patterns("replay_buffer"))
    with pytest.raises(ValueError, match="has a checkpoint of its own"):  # a run of its own, not a member
        pack_run(group, tmp_path / "bad", members=[group.parent / "copy"])
    with pytest.raises(ValueError, match="not a folder beside"):  # unpack_run could not put it back
        pack_run(group, tmp_path / "bad", members=[tmp_path])
    shutil.rmtree(group.parent / "copy")
    packed = pack_run(group, tmp_path / "repo" / group.name, members=members)
    assert not (packed / "replay_buffer").exists()
    assert (packed / "members" / "made_seed1" / "best_policy.pt").exists()
    (tmp_path / "runs").rename(tmp_path / "gone")  # the machine's disk did not last
    unpack_run(packed, group)
    assert checkpoint_frames(group) == 600 and all((m / "density.pt").exists() for m in members)
    proc = _run_ndi(tmp_path / "runs", *args, "sac.total_frames=900")
    assert "has no ['replay_buffer']: left as they are" in proc.stderr + proc.stdout
    ckpt = torch.load(group / "checkpoint.pt", weights_only=True)
    # the buffer holds only what the restored policies collected after the resume (300 frames of each seed)
    assert ckpt["counters"]["frames"] == 900 and ckpt["objects"]["replay_buffer"]["size"] == 2 * 300
    for member in members:
        rows = (member / "logs" / "scalars" / "eval" / "return.csv").read_text().split()
        assert [int(r.split(",")[0]) for r in rows] == [300, 600, 900]  # the seed's history, then on from it
        # no update before the refill's 200 frames: the actor's loss is logged again only from 800 frames on
        steps = [int(float(r.split(",")[0])) for r in
                 (member / "logs" / "scalars" / "train" / "loss_actor.csv").read_text().split()]
        assert max(s for s in steps if s <= 600) == 600 and min(s for s in steps if s > 600) == 800


@pytest.mark.slow
def test_ndi_lockstep_seeds_each_beat_the_random_policy_with_margin(tmp_path):
    _run_ndi(tmp_path, "lockstep.seeds=[0,1,2]", "sac.total_frames=3000", "eval.interval=1000", "eval.episodes=5",
             "logger.exp_name=learn")
    returns = [torch.load(tmp_path / "learn" / POINT_REACH_ID / f"made_seed{s}" / "final_policy.pt",
                          weights_only=True)["eval_return"] for s in (0, 1, 2)]
    assert_beats_random(returns, point_reach_random_returns())


@pytest.mark.parametrize("script,method,log,extra", [
    ("red_sac_lockstep.py", "red", "imitation_return", ["red.hidden_sizes=[32,32]", "red.epochs=20", "bc_pretrain.epochs=5"]),
    ("gail_sac_lockstep.py", "gail", "return", ["discriminator.hidden_sizes=[32,32]", "discriminator.gradient_penalty=10"]),
])
def test_baseline_lockstep_seeds_each_write_their_run(tmp_path, script, method, log, extra):
    cmd = [sys.executable, str(ROOT / "examples" / script), f"logger.log_dir={tmp_path}", "lockstep.seeds=[0,1]",
           "sac.total_frames=400", "sac.init_random_frames=200", "eval.interval=200", "sac.hidden_sizes=[32,32]",
           "sac.batch_size=64", "progress=false", "threads=1", *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    records = collect_runs(tmp_path)
    assert sorted((r.spec.method, r.spec.seed, r.status) for r in records) == [(method, 0, "done"), (method, 1, "done")]
    for record in records:
        folder = tmp_path / f"{method}_sac" / POINT_REACH_ID / f"seed{record.spec.seed}"
        rows = (folder / "logs" / "scalars" / "eval" / f"{log}.csv").read_text().split()
        assert [int(r.split(",")[0]) for r in rows] == [200, 400]
        assert_training_episodes(folder, frames=400, max_steps=50)
    assert records[0].eval_return != records[1].eval_return
