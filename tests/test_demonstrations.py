import pytest
import torch
from tensordict import TensorDict

from torchrl_ndi.data import (
    drop_first_steps,
    load_demonstrations,
    save_demonstrations,
    select_trajectories,
    validate_transitions,
)
from torchrl_ndi.density import MADE
from torchrl_ndi.envs import POINT_REACH_ID
from torchrl_ndi.envs.point_reach import PointReachExpert
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.objectives import DensityNLLLoss
from torchrl_ndi.training import fit_density


@pytest.fixture(scope="module")
def pool():
    return expert_demonstrations(POINT_REACH_ID, num_trajectories=25, seed=0)


def test_pool_shapes_and_dtypes(pool):
    assert pool["observation"].shape[-1] == 2 and pool["action"].shape[-1] == 2
    assert pool["observation"].dtype == torch.float32
    assert pool["next", "terminated"].dtype == torch.bool
    assert torch.unique(pool["trajectory"]).numel() == 25
    assert pool.shape[0] == 25 * 50  # PointReach's expert never falls: full 50-step episodes


def test_built_in_pool_is_one_pool_whatever_the_callers_random_state(pool):
    # the expert's sampled actions come from a generator seeded with BUILT_IN_EXPERT_SEED inside
    # fork_rng: neither the caller's torch seed nor what the caller drew before changes the pool,
    # and recording it leaves the caller's stream where it was
    torch.manual_seed(123)
    torch.rand(17)
    state = torch.random.get_rng_state()
    again = expert_demonstrations(POINT_REACH_ID, num_trajectories=25, seed=0)
    assert torch.equal(torch.random.get_rng_state(), state)
    for key in ("observation", "action", ("next", "observation")):
        assert torch.equal(again.get(key), pool.get(key)), key
    # the actions are really sampled (RANDOM exploration), not the expert's mean action: a fixed
    # pool, not a noiseless one
    mean_action = PointReachExpert()(again["observation"])
    assert (again["action"] - mean_action).abs().max() > 0.05


def test_subsampling_by_seed_is_repeatable(pool):
    a = select_trajectories(pool, 4, seed=7)
    b = select_trajectories(pool, 4, seed=7)
    c = select_trajectories(pool, 4, seed=8)
    assert torch.equal(a["observation"], b["observation"])
    assert not torch.equal(torch.unique(a["trajectory"]), torch.unique(c["trajectory"]))
    assert torch.unique(a["trajectory"]).numel() == 4
    with pytest.raises(ValueError, match="between 1 and 25"):
        select_trajectories(pool, 26, seed=0)


def test_drop_first_steps_drops_each_trajectorys_start_and_only_it(pool):
    # interleave two trajectories' rows, so the drop cannot rely on contiguous blocks
    a = select_trajectories(pool, 2, seed=3)
    ids = torch.unique(a["trajectory"])
    first, second = a[a["trajectory"] == ids[0]], a[a["trajectory"] == ids[1]]
    mixed = torch.stack([first, second], dim=1).reshape(-1)
    kept = drop_first_steps(mixed, 10)
    assert kept.shape[0] == 2 * (50 - 10)
    for tid, traj in ((ids[0], first), (ids[1], second)):
        assert torch.equal(kept[kept["trajectory"] == tid]["observation"], traj["observation"][10:])
    assert drop_first_steps(a, 0) is a
    via_source = expert_demonstrations(POINT_REACH_ID, num_trajectories=2, seed=3, skip_first_steps=10)
    recorded = expert_demonstrations(POINT_REACH_ID, num_trajectories=2, seed=3)
    assert torch.equal(via_source["observation"], drop_first_steps(recorded, 10)["observation"])
    with pytest.raises(ValueError, match="leave nothing of trajectories"):
        drop_first_steps(a, 50)
    with pytest.raises(ValueError, match="int >= 0"):
        drop_first_steps(a, -1)
    with pytest.raises(KeyError, match="trajectory"):
        drop_first_steps(a.exclude("trajectory"), 1)


def test_save_load_round_trip_and_corruption(tmp_path, pool):
    path = save_demonstrations(pool, tmp_path / "demos.pt", metadata={"env_id": POINT_REACH_ID})
    data, meta = load_demonstrations(path)
    assert meta["env_id"] == POINT_REACH_ID
    for key in pool.keys(True, True):
        assert torch.equal(data.get(key), pool.get(key)), key
    assert not list(tmp_path.glob("*.tmp"))  # atomic: no temporary left behind
    raw = path.read_bytes()
    (tmp_path / "cut.pt").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ValueError, match="cut.pt"):
        load_demonstrations(tmp_path / "cut.pt")
    with pytest.raises(FileNotFoundError):
        load_demonstrations(tmp_path / "missing.pt")
    with pytest.raises(ValueError, match="not of 'Hopper-v5'"):
        expert_demonstrations("Hopper-v5", num_trajectories=1, seed=0, path=path)


def test_bad_demonstrations_get_clear_errors(pool):
    made = MADE(2, 2, hidden_sizes=(8,))
    loss = DensityNLLLoss(made)
    nan = pool.clone()
    nan["observation"][3, 0] = float("nan")
    with pytest.raises(ValueError, match="NaN or infinite.*\\[3\\]"):
        fit_density(loss, nan, epochs=1, progress=False)
    with pytest.raises(ValueError, match="empty"):
        fit_density(loss, pool[:0], epochs=1, progress=False)
    with pytest.raises(KeyError, match="lacks the key .{1,3}action"):
        fit_density(loss, pool.exclude("action"), epochs=1, progress=False)
    with pytest.raises(ValueError, match="size 3 but 2 was expected"):
        wrong = TensorDict(observation=torch.randn(10, 3), action=torch.randn(10, 2), batch_size=[10])
        fit_density(loss, wrong, epochs=1, progress=False)
    with pytest.raises(TypeError, match="floating point"):
        validate_transitions(TensorDict(observation=torch.ones(4, 2, dtype=torch.long),
                                        action=torch.randn(4, 2), batch_size=[4]))
    with pytest.raises(ValueError, match="one batch dimension"):
        validate_transitions(pool.reshape(25, 50))
    with pytest.raises(ValueError, match="no built-in demonstrations"):
        expert_demonstrations("Pendulum-v1", num_trajectories=1, seed=0)


def test_a_flipped_byte_fails_the_checksum(tmp_path, pool):
    data = pool[:100].clone()
    data["observation"][0, 0] = 1234.5  # a sentinel whose bytes are found in the file
    path = save_demonstrations(data, tmp_path / "demos.pt")
    raw = bytearray(path.read_bytes())
    at = raw.find(torch.tensor([1234.5]).numpy().tobytes())
    assert at >= 0
    raw[at + 3] ^= 0x01  # one bit of the exponent's byte
    path.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match=r"demos\.pt fails its checksum.*Record the demonstrations again"):
        load_demonstrations(path)


def test_an_edited_done_flag_fails_the_checksum(tmp_path, pool):
    path = save_demonstrations(pool[:100], tmp_path / "demos.pt")
    payload = torch.load(path, weights_only=True)
    payload["tensors"]["next.done"][5] = ~payload["tensors"]["next.done"][5]
    torch.save(payload, path)
    with pytest.raises(ValueError, match="fails its checksum"):
        load_demonstrations(path)


def test_files_without_a_checksum_load_with_a_warning(tmp_path, pool, caplog):
    path = save_demonstrations(pool[:100], tmp_path / "demos.pt")
    payload = torch.load(path, weights_only=True)
    del payload["sha256"]
    torch.save(payload, path)
    data, _ = load_demonstrations(path)
    assert data.shape == (100,) and "no checksum" in caplog.text


def test_nan_reward_is_refused(pool):
    data = pool[:100].clone()
    data["next", "reward"][3] = float("nan")
    with pytest.raises(ValueError, match=r"\('next', 'reward'\).*NaN"):
        validate_transitions(data, require_next=True)
