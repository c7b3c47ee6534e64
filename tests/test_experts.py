"""Shipped experts: export, checksums, loaders, generation on demand, and bad files."""
import json
from pathlib import Path

import pytest
import torch

from torchrl.envs.utils import ExplorationType

from torchrl_ndi.agents import make_sac_actor
from torchrl_ndi.data import collect_demonstrations
from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.experts import (
    ExpertManifest,
    available_experts,
    expert_directory,
    export_expert,
    load_shipped_demonstrations,
    load_expert_policy,
    record_filtered_trajectories,
)
from torchrl_ndi.training import evaluate_policy

FIXTURES = Path(__file__).parent / "data" / "experts"


def _manifest(**overrides):
    fields = dict(
        env_id=POINT_REACH_ID, observation_dim=2, action_dim=2, hidden_sizes=[16], gymnasium_version="x",
        mujoco_version="x", torchrl_version="x", training_frames=0, training_seed=0, command="test",
        expert_return_mean=0.0, expert_return_std=1.0, random_return_mean=0.0, random_return_std=1.0,
        evaluation_episodes=1, num_trajectories=6, max_steps=20, demo_seed=100,
        demo_exploration="deterministic", shipped_trajectories=6,
    )
    fields.update(overrides)
    return ExpertManifest(**fields)


@pytest.fixture()
def exported(tmp_path):
    """An untrained actor exported with 6 trajectories, 2 of them shipped, the rest generated."""
    env = make_env(POINT_REACH_ID)
    actor = make_sac_actor(env.observation_spec["observation"], env.action_spec, hidden_sizes=(16,))
    demos = collect_demonstrations(env, actor, indices=range(6), seed=100, seed_each=True, max_steps=20)
    returns = torch.stack([demos["next", "reward"][demos["trajectory"] == i].sum() for i in range(6)])
    manifest = _manifest(expert_return_mean=returns.mean().item(), expert_return_std=returns.std().item(),
                         shipped_trajectories=2)
    root = tmp_path / "experts"
    export_expert(manifest, actor, demos, expert_directory(POINT_REACH_ID, root=root))
    return root, actor, demos


def test_round_trip_policy_and_demonstrations(exported, tmp_path):
    root, actor, demos = exported
    assert available_experts(root=root) == [POINT_REACH_ID]
    loaded = load_expert_policy(POINT_REACH_ID, root=root)
    for name, value in actor.state_dict().items():
        torch.testing.assert_close(loaded.state_dict()[name], value)
    # 2 trajectories shipped + 4 generated on demand, identical to the original recording
    all6 = load_shipped_demonstrations(POINT_REACH_ID, num_trajectories=6, seed=0, root=root, cache_dir=tmp_path / "c")
    assert torch.unique(all6["trajectory"]).tolist() == list(range(6))
    order = torch.argsort(all6["trajectory"], stable=True)
    torch.testing.assert_close(all6["observation"][order], demos["observation"])
    assert all6["observation"].dtype == torch.float32 and all6["action"].shape[-1] == 2
    assert list((tmp_path / "c").rglob("generated-*.pt"))  # cached for next time
    a = load_shipped_demonstrations(POINT_REACH_ID, num_trajectories=3, seed=4, root=root, cache_dir=tmp_path / "c")
    b = load_shipped_demonstrations(POINT_REACH_ID, num_trajectories=3, seed=4, root=root, cache_dir=tmp_path / "c")
    assert torch.equal(a["observation"], b["observation"])
    # a corrupted cache (one tensor edited) is noticed by its checksum and generated again
    (cache,) = (tmp_path / "c").rglob("generated-*.pt")
    payload = torch.load(cache, weights_only=True)
    payload["tensors"]["observation"][0, 0] = -1.5e38
    torch.save(payload, cache)
    again = load_shipped_demonstrations(POINT_REACH_ID, num_trajectories=6, seed=0, root=root, cache_dir=tmp_path / "c")
    torch.testing.assert_close(again["observation"], all6["observation"])


def test_checksum_mismatch_and_truncation_are_reported(exported):
    root, _, _ = exported
    folder = expert_directory(POINT_REACH_ID, root=root)
    demos_file = folder / "demos.pt"
    raw = demos_file.read_bytes()
    demos_file.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ValueError, match="Checksum mismatch for .*demos.pt"):
        load_shipped_demonstrations(POINT_REACH_ID, num_trajectories=1, seed=0, root=root)
    (folder / "policy.pt").unlink()
    with pytest.raises(FileNotFoundError, match="policy.pt"):
        load_expert_policy(POINT_REACH_ID, root=root)


def test_wrong_env_and_shape_mismatch(exported, tmp_path):
    root, _, _ = exported
    with pytest.raises(ValueError, match="no shipped expert for 'Hopper-v5'"):
        load_expert_policy("Hopper-v5", root=root)
    manifest_path = expert_directory(POINT_REACH_ID, root=root) / "manifest.json"
    raw = json.loads(manifest_path.read_text())
    raw["observation_dim"] = 5
    manifest_path.write_text(json.dumps(raw))
    with pytest.raises(ValueError, match="observations of size 5"):
        load_expert_policy(POINT_REACH_ID, root=root)
    manifest_path.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_expert_policy(POINT_REACH_ID, root=root)


def test_generated_demonstrations_must_match_the_manifest(tmp_path):
    env = make_env(POINT_REACH_ID)
    actor = make_sac_actor(env.observation_spec["observation"], env.action_spec, hidden_sizes=(16,))
    demos = collect_demonstrations(env, actor, indices=range(3), seed=100, seed_each=True, max_steps=20)
    # a manifest claiming a far better expert than this policy: generation must refuse
    manifest = _manifest(expert_return_mean=1000.0, expert_return_std=1.0, num_trajectories=3, shipped_trajectories=1)
    export_expert(manifest, actor, demos, expert_directory(POINT_REACH_ID, root=tmp_path))
    with pytest.raises(ValueError, match="does not reproduce the expert"):
        load_shipped_demonstrations(POINT_REACH_ID, num_trajectories=3, seed=0, root=tmp_path, cache_dir=tmp_path / "c")


@pytest.mark.skipif(not (FIXTURES / "torchrl_ndi--PointReach-v0").is_dir(), reason="fixture expert not built")
def test_shipped_fixture_expert_is_far_above_random():
    manifest = ExpertManifest.read(FIXTURES / "torchrl_ndi--PointReach-v0")
    actor = load_expert_policy(POINT_REACH_ID, root=FIXTURES)
    env = make_env(POINT_REACH_ID, seed=999)
    expert = evaluate_policy(env, actor, num_episodes=5, max_steps=50)
    random = evaluate_policy(env, lambda td: td.set("action", env.action_spec.rand()), num_episodes=20, max_steps=50)
    assert expert.returns.min() > random.returns.max()
    assert expert.mean_return == pytest.approx(manifest.expert_return_mean, abs=4 * manifest.expert_return_std + 1.0)
    demos = load_shipped_demonstrations(POINT_REACH_ID, num_trajectories=4, seed=0, root=FIXTURES)
    assert torch.unique(demos["trajectory"]).numel() == 4


SHIPPED = {"Hopper-v5": (11, 3), "Walker2d-v5": (17, 6), "HalfCheetah-v5": (17, 6), "Ant-v5": (105, 8),
           "Humanoid-v5": (348, 17)}


@pytest.mark.parametrize("env_id", sorted(SHIPPED))
def test_shipped_mujoco_expert_and_demonstrations(env_id):
    if env_id not in available_experts():
        pytest.skip(f"no shipped {env_id} expert")
    obs_dim, act_dim = SHIPPED[env_id]
    manifest = ExpertManifest.read(expert_directory(env_id))
    assert manifest.num_trajectories >= 25 and manifest.evaluation_episodes >= 10
    demos = load_shipped_demonstrations(env_id, num_trajectories=2, seed=3)  # checksums verified
    again = load_shipped_demonstrations(env_id, num_trajectories=2, seed=3)
    assert torch.equal(demos["observation"], again["observation"])  # sub-sampling by seed repeats
    assert demos.shape == (2000,) and demos["observation"].shape[-1] == obs_dim and demos["action"].shape[-1] == act_dim
    assert demos["observation"].dtype == torch.float32 and demos["next", "terminated"].dtype == torch.bool
    per_trajectory = [demos["next", "reward"][demos["trajectory"] == t].sum().item()
                      for t in torch.unique(demos["trajectory"])]
    assert min(per_trajectory) > manifest.expert_return_mean - 4 * manifest.expert_return_std - 1.0
    # the shipped policy on a short rollout: far above the random policy's whole-episode return
    env = make_env(env_id, seed=7)
    short = evaluate_policy(env, load_expert_policy(env_id), num_episodes=1, max_steps=200)
    assert short.lengths.item() == 200
    # (200 of 1000 steps: a tenth of the expert's gap over random, and well clear of random's spread)
    gap = manifest.expert_return_mean - manifest.random_return_mean
    assert short.mean_return > manifest.random_return_mean + max(0.1 * gap, 5 * manifest.random_return_std)


def test_full_length_filter_keeps_and_regenerates_the_listed_seeds(tmp_path):
    """Hopper with an untrained policy falls early in most episodes: only full ones are kept."""
    env = make_env("Hopper-v5")
    torch.manual_seed(0)
    actor = make_sac_actor(env.observation_spec["observation"], env.action_spec, hidden_sizes=(16,))
    kw = dict(demo_seed=100, max_steps=20, exploration="random")
    every = collect_demonstrations(env, actor, indices=range(12), seed=100, seed_each=True, max_steps=20,
                                   exploration_type=ExplorationType.RANDOM)
    lengths = [int((every["trajectory"] == i).sum()) for i in range(12)]
    full = [i for i, n in enumerate(lengths) if n == 20]
    assert 3 <= len(full) < 12  # the fixture is meaningful: some episodes end early, some do not
    demos, indices = record_filtered_trajectories(env, actor, count=3, max_attempts=12, **kw)
    assert indices == full[:3] and demos.shape == (60,)
    with pytest.raises(RuntimeError, match=f"only {len(full)} of 12 trajectories ran all 20 steps"):
        record_filtered_trajectories(env, actor, count=len(full) + 1, max_attempts=12, **kw)
    every_returns = [every["next", "reward"][every["trajectory"] == i].sum().item() for i in range(12)]
    bar = sorted(every_returns)[6]  # the upper half of the episodes, however long
    _, by_return = record_filtered_trajectories(env, actor, count=6, max_attempts=12, full_length=False,
                                                min_return=bar, **kw)
    assert by_return == [i for i, r in enumerate(every_returns) if r >= bar]

    returns = torch.stack([demos["next", "reward"][demos["trajectory"] == i].sum() for i in indices])
    manifest = _manifest(env_id="Hopper-v5", observation_dim=11, action_dim=3, max_steps=20, demo_seed=100,
                         demo_exploration="random", num_trajectories=3, shipped_trajectories=1, demo_indices=indices,
                         demo_filter="full_length",
                         expert_return_mean=returns.mean().item(), expert_return_std=returns.std().item())
    export_expert(manifest, actor, demos, expert_directory("Hopper-v5", root=tmp_path))
    loaded = load_shipped_demonstrations("Hopper-v5", num_trajectories=3, seed=0, root=tmp_path,
                                        cache_dir=tmp_path / "cache")
    assert sorted(torch.unique(loaded["trajectory"]).tolist()) == indices  # 1 shipped, 2 regenerated
    for i in indices:
        assert torch.equal(loaded["observation"][loaded["trajectory"] == i], demos["observation"][demos["trajectory"] == i])

    # re-exported with the same policy but every episode kept: the cache must not serve the old seeds
    first3 = every[every["trajectory"] < 3]
    returns = torch.stack([first3["next", "reward"][first3["trajectory"] == i].sum() for i in range(3)])
    export_expert(_manifest(env_id="Hopper-v5", observation_dim=11, action_dim=3, max_steps=20, demo_seed=100,
                            demo_exploration="random", num_trajectories=3, shipped_trajectories=1,
                            expert_return_mean=returns.mean().item(), expert_return_std=returns.std().item()),
                  actor, first3, expert_directory("Hopper-v5", root=tmp_path))
    reloaded = load_shipped_demonstrations("Hopper-v5", num_trajectories=3, seed=0, root=tmp_path,
                                          cache_dir=tmp_path / "cache")
    assert sorted(torch.unique(reloaded["trajectory"]).tolist()) == [0, 1, 2]
    assert torch.equal(reloaded["observation"][reloaded["trajectory"] == 2], every["observation"][every["trajectory"] == 2])

    # a manifest whose seed list does not match num_trajectories is refused, naming the file
    export_expert(manifest, actor, demos, expert_directory("Hopper-v5", root=tmp_path))
    path = expert_directory("Hopper-v5", root=tmp_path) / "manifest.json"
    raw = json.loads(path.read_text())
    raw["demo_indices"] = indices[:2]
    path.write_text(json.dumps(raw))
    with pytest.raises(ValueError, match="manifest.json: demo_indices must list 3 distinct seed offsets"):
        ExpertManifest.read(path.parent)
