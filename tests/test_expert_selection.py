"""Expert selection: kept policies, paired held-out scoring, and the train -> select -> export scripts."""
from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from torchrl_ndi.agents import make_sac_actor
from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.experts import ExpertManifest, expert_directory, load_expert_policy
from torchrl_ndi.training import BestPolicyEvaluator, score_policies

from conftest import assert_resumed_from_light_copy

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).parent / "data" / "experts"


def _actor(env, hidden=(16,)):
    return make_sac_actor(env.observation_spec["observation"], env.action_spec, hidden_sizes=hidden)


def test_evaluator_keeps_every_policy_and_the_best(tmp_path):
    env = make_env(POINT_REACH_ID, seed=1)
    actor = _actor(env)
    evaluator = BestPolicyEvaluator(env, actor, episodes=2, max_steps=20, path=tmp_path / "best.pt",
                                    keep_dir=tmp_path / "kept")
    returns = []
    for frames in (100, 200, 300):
        with torch.no_grad():
            for p in actor.parameters():
                p.add_(torch.randn_like(p))
        returns.append(evaluator.evaluate(frames)[0].mean_return)
    kept = sorted((tmp_path / "kept").glob("policy_*.pt"))
    assert [torch.load(p, weights_only=True)["frames"] for p in kept] == [100, 200, 300]
    assert [torch.load(p, weights_only=True)["eval_return"] for p in kept] == pytest.approx(returns)
    best = torch.load(tmp_path / "best.pt", weights_only=True)
    assert best["eval_return"] == pytest.approx(max(returns))
    # the kept file of the best evaluation holds the same weights as best.pt
    same = torch.load(kept[returns.index(max(returns))], weights_only=True)["actor"]
    assert all(torch.equal(same[k], v) for k, v in best["actor"].items())


def test_a_resumed_evaluator_never_overwrites_a_better_saved_policy(tmp_path):
    """Issue 16, case 7: killed after a new best was written but before the next checkpoint."""
    env = make_env(POINT_REACH_ID, seed=1)
    evaluator = BestPolicyEvaluator(env, _actor(env), episodes=2, max_steps=20, path=tmp_path / "best.pt")
    evaluator.evaluate(100)
    on_disk = torch.load(tmp_path / "best.pt", weights_only=True)["score"]
    resumed = BestPolicyEvaluator(env, _actor(env), episodes=2, max_steps=20, path=tmp_path / "best.pt")
    resumed.load_state_dict({"best": torch.tensor(on_disk - 50.0)})  # the older checkpoint's best
    assert resumed.best == pytest.approx(on_disk)
    resumed.load_state_dict({"best": torch.tensor(on_disk + 5.0)})  # a checkpoint that knows better
    assert resumed.best == pytest.approx(on_disk + 5.0)


@pytest.mark.skipif(not (FIXTURES / "torchrl_ndi--PointReach-v0").is_dir(), reason="fixture expert not built")
def test_score_policies_is_paired_and_ranks_the_expert_first(tmp_path):
    env = make_env(POINT_REACH_ID)
    expert = load_expert_policy(POINT_REACH_ID, root=FIXTURES)
    hidden = tuple(ExpertManifest.read(FIXTURES / "torchrl_ndi--PointReach-v0").hidden_sizes)
    untrained = _actor(env, hidden)
    for name, policy in (("expert", expert), ("untrained", untrained)):
        torch.save({"actor": policy.state_dict(), "frames": 1, "eval_return": 0.0}, tmp_path / f"{name}.pt")
    files = [tmp_path / "untrained.pt", tmp_path / "expert.pt", tmp_path / "expert.pt"]
    scores = score_policies(env, _actor(env, hidden), files, seed=5, episodes=6, max_steps=50)
    # the same policy twice meets the same episodes: identical returns, not just close ones
    assert torch.equal(scores[1].result.returns, scores[2].result.returns)
    assert scores[1].result.returns.min() > scores[0].result.returns.max()


def test_score_policies_bad_input(tmp_path):
    env = make_env(POINT_REACH_ID)
    actor = _actor(env)
    with pytest.raises(ValueError, match="no policy files"):
        score_policies(env, actor, [], seed=0, episodes=1, max_steps=5)
    torch.save({"weights": {}}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match=r"other\.pt: not a policy file .*missing \['actor', 'eval_return', 'frames'\]"):
        score_policies(env, actor, [tmp_path / "other.pt"], seed=0, episodes=1, max_steps=5)
    (tmp_path / "cut.pt").write_bytes(b"\x80\x02garbage")
    with pytest.raises(ValueError, match=r"cut\.pt: not a readable policy file"):
        score_policies(env, actor, [tmp_path / "cut.pt"], seed=0, episodes=1, max_steps=5)


def _script(name: str, *overrides: str) -> None:
    cmd = [sys.executable, str(ROOT / "examples" / name), *overrides]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]


def test_train_select_export_scripts(tmp_path):
    """train_expert keeps its policies, select_expert picks the held-out best, export ships that one."""
    _script("train_expert.py", f"env.name={POINT_REACH_ID}", "env.max_episode_steps=50", f"logger.log_dir={tmp_path}",
            "sac.total_frames=1500", "sac.init_random_frames=500", "sac.frames_per_batch=250", "sac.batch_size=64",
            "sac.hidden_sizes=[32]", "eval.interval=500", "eval.episodes=2", "eval.keep_policies=true",
            "checkpoint.interval=500", "progress=false", "threads=1")
    run_dir = tmp_path / "expert" / POINT_REACH_ID / "seed0"
    kept = sorted((run_dir / "policies").glob("policy_*.pt"))
    assert [torch.load(p, weights_only=True)["frames"] for p in kept] == [500, 1000, 1500]

    _script("select_expert.py", f"run_dir={run_dir}", "episodes=4", "max_steps=50", "min_frames=1000", "threads=1")
    with open(run_dir / "selection.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["frames"]) for r in rows] == [1000, 1500]  # min_frames drops the 500-frame policy
    winner = max(rows, key=lambda r: float(r["heldout_return_mean"]))
    selected = torch.load(run_dir / "selected_policy.pt", weights_only=True)
    assert selected["frames"] == int(winner["frames"]) and selected["select_by"] == "heldout_return"
    assert selected["score"] == pytest.approx(float(winner["heldout_return_mean"]), abs=0.1)

    # a second round: every policy a finalist, the winner is the best of that round, on its own episodes
    _script("select_expert.py", f"run_dir={run_dir}", "episodes=2", "max_steps=50", "finalists=3",
            "finalist_episodes=3", "finalist_seed=99", "out=final.pt", "threads=1")
    with open(run_dir / "selection.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 3 and all(r["final_return_mean"] for r in rows)
    winner = max(rows, key=lambda r: float(r["final_return_mean"]))
    final = torch.load(run_dir / "final.pt", weights_only=True)
    assert final["frames"] == int(winner["frames"]) and (final["heldout_seed"], final["heldout_episodes"]) == (99, 3)
    assert final["score"] == pytest.approx(float(winner["final_return_mean"]), abs=0.1)

    _script("export_expert.py", f"run_dir={run_dir}", "policy_file=selected_policy.pt", f"out_root={tmp_path / 'out'}",
            "num_trajectories=2", "max_steps=50", "evaluation_episodes=2", f"hydra.run.dir={tmp_path / 'export'}")
    manifest = ExpertManifest.read(expert_directory(POINT_REACH_ID, root=tmp_path / "out"))
    assert manifest.training_frames == selected["frames"]
    assert "eval.keep_policies=true" in manifest.command
    shipped = load_expert_policy(POINT_REACH_ID, root=tmp_path / "out")
    assert all(torch.equal(shipped.state_dict()[k], v) for k, v in selected["actor"].items())


def test_train_expert_resumes_from_a_light_copy_in_place_and_refills_its_buffer_first(tmp_path):
    # learner_vs_sb3.py's long runs are kept in the repository between sessions as light copies (issue 15)
    from torchrl_ndi.training import checkpoint_frames, pack_run, unpack_run

    def train(log_dir: Path, frames: int) -> None:
        _script("train_expert.py", f"env.name={POINT_REACH_ID}", "env.max_episode_steps=50", f"logger.log_dir={log_dir}",
                f"sac.total_frames={frames}", "sac.init_random_frames=200", "sac.frames_per_batch=50",
                "sac.batch_size=32", "sac.hidden_sizes=[32]", "eval.interval=300", "eval.episodes=2",
                "checkpoint.interval=300", "progress=false", "threads=1", "logger.backend=csv")

    train(tmp_path / "runs", 600)
    run_dir = tmp_path / "runs" / "expert" / POINT_REACH_ID / "seed0"
    full = torch.load(run_dir / "checkpoint.pt", weights_only=True)
    packed = pack_run(run_dir, tmp_path / "repo" / "seed0")
    (tmp_path / "runs").rename(tmp_path / "gone")  # the machine's disk did not last
    unpack_run(packed, run_dir)
    assert checkpoint_frames(run_dir) == 600 and not (run_dir / "replay_buffer").exists()
    train(tmp_path / "runs", 900)
    # no update during the refill's 200 frames, then the restored networks trained on
    assert_resumed_from_light_copy(run_dir, full, frames=900, resumed_at=600, refill=200, eval_steps=[300, 600, 900])
