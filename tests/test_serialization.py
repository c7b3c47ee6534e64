import pytest
import torch

from torchrl_ndi.density import MADE, EnergyModel, load_density, save_density
from torchrl_ndi.training import Checkpointer


@pytest.mark.parametrize("cls", [MADE, EnergyModel])
def test_density_round_trip_keeps_standardisation(tmp_path, cls):
    model = cls(3, 2, hidden_sizes=(16, 16))
    model.fit_standardization(torch.randn(50, 3) * 4 + 1, torch.randn(50, 2))
    model.eval()
    path = save_density(model, tmp_path / "q.pt")
    back = load_density(path).eval()
    obs, act = torch.randn(10, 3), torch.randn(10, 2)
    torch.testing.assert_close(model.log_prob(obs, act), back.log_prob(obs, act))
    torch.testing.assert_close(model.scale, back.scale)


def test_density_load_errors(tmp_path):
    (tmp_path / "junk.pt").write_bytes(b"not a torch file")
    with pytest.raises(ValueError, match="junk.pt"):
        load_density(tmp_path / "junk.pt")
    with pytest.raises(FileNotFoundError):
        load_density(tmp_path / "none.pt")


def test_checkpointer_round_trip(tmp_path):
    net = torch.nn.Linear(3, 3)
    opt = torch.optim.Adam(net.parameters())
    net(torch.randn(2, 3)).sum().backward()
    opt.step()
    ckpt = Checkpointer(tmp_path / "run" / "ckpt.pt")
    ckpt.save({"net": net, "opt": opt}, frames=123)
    net2 = torch.nn.Linear(3, 3)
    opt2 = torch.optim.Adam(net2.parameters())
    counters = ckpt.restore({"net": net2, "opt": opt2})
    assert counters["frames"] == 123
    torch.testing.assert_close(net.weight, net2.weight)
    assert opt2.state_dict()["state"][0]["step"] == 1
    with pytest.raises(KeyError, match="another kind of run"):
        ckpt.restore({"net": net2, "other": opt2})


def test_replay_buffer_state_saves_only_filled_rows(tmp_path):
    from tensordict import TensorDict
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    from torchrl_ndi.training import ReplayBufferState

    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(100_000), batch_size=4)
    rb.extend(TensorDict(obs=torch.randn(120, 10), batch_size=[120]))
    ckpt = Checkpointer(tmp_path / "rb.pt")
    ckpt.save({"rb": ReplayBufferState(rb)})
    # 120 rows x 10 floats is ~5 KB; the pre-allocated 100k-row storage would be ~4 MB
    assert ckpt.path.stat().st_size < 100_000
    back = TensorDictReplayBuffer(storage=LazyTensorStorage(100_000), batch_size=4)
    ckpt.restore({"rb": ReplayBufferState(back)})
    assert len(back) == 120
    torch.testing.assert_close(back.storage[:120]["obs"], rb.storage[:120]["obs"])


def _block_buffer(capacity: int):
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    return TensorDictReplayBuffer(storage=LazyTensorStorage(capacity), batch_size=4)


def _rows(n: int, offset: int = 0):
    from tensordict import TensorDict

    return TensorDict(obs=torch.arange(offset, offset + n, dtype=torch.float32)[:, None].expand(n, 3).clone(),
                      done=torch.zeros(n, 1, dtype=torch.bool), batch_size=[n])


def test_block_checkpoints_rewrite_only_changed_blocks_and_restore_exactly(tmp_path):
    """Issue 16, case 8: an unchanged block is never written again; a save costs one block of memory."""
    from torchrl_ndi.training import ReplayBufferState

    rb = _block_buffer(1000)
    rb.extend(_rows(250))
    state = ReplayBufferState(rb, directory=tmp_path / "blocks", block_rows=100)
    ckpt = Checkpointer(tmp_path / "ckpt.pt")
    ckpt.save({"rb": state})
    first = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "blocks").iterdir()}
    assert len(first) == 3 and ckpt.path.stat().st_size < 20_000  # the rows live in the blocks
    rb.extend(_rows(30, offset=250))  # fills block 2 (50 -> 80 rows)
    ckpt.save({"rb": state})
    listing = torch.load(ckpt.path, weights_only=True)["objects"]["rb"]
    assert listing["written"] == [2]
    after = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "blocks").iterdir()}
    assert {k: v for k, v in after.items() if k in first and k.startswith(("block00000", "block00001"))} == \
        {k: v for k, v in first.items() if k.startswith(("block00000", "block00001"))}
    back = _block_buffer(1000)
    ckpt.restore({"rb": ReplayBufferState(back, directory=tmp_path / "blocks", block_rows=100)})
    assert len(back) == 280
    torch.testing.assert_close(back.storage[:280]["obs"], rb.storage[:280]["obs"])
    assert back.writer.state_dict() == rb.writer.state_dict()


def test_block_checkpoints_follow_a_wrapped_buffer(tmp_path):
    from torchrl_ndi.training import ReplayBufferState

    rb = _block_buffer(300)
    rb.extend(_rows(300))
    state = ReplayBufferState(rb, directory=tmp_path / "blocks", block_rows=100)
    state.state_dict()
    rb.extend(_rows(120, offset=1000))  # overwrites rows 0-119: blocks 0 and 1 change, block 2 does not
    assert state.state_dict()["written"] == [0, 1]
    back = _block_buffer(300)
    ReplayBufferState(back, directory=tmp_path / "blocks", block_rows=100).load_state_dict(state.state_dict())
    torch.testing.assert_close(back.storage[:300]["obs"], rb.storage[:300]["obs"])
    rb.extend(_rows(5, offset=2000))  # the cursor goes on from the same place
    back.extend(_rows(5, offset=2000))
    torch.testing.assert_close(back.storage[:300]["obs"], rb.storage[:300]["obs"])


def test_a_save_killed_before_the_checkpoint_keeps_the_previous_one_whole(tmp_path):
    """Blocks are written under new names: the last checkpoint's files survive a save that never finished."""
    from torchrl_ndi.training import ReplayBufferState

    rb = _block_buffer(1000)
    rb.extend(_rows(150))
    ckpt = Checkpointer(tmp_path / "ckpt.pt")
    ckpt.save({"rb": ReplayBufferState(rb, directory=tmp_path / "blocks", block_rows=100)})
    # a later process: restores, changes the data, writes its blocks, and is killed before checkpoint.pt
    state = ReplayBufferState(_block_buffer(1000), directory=tmp_path / "blocks", block_rows=100)
    ckpt.restore({"rb": state})
    state.replay_buffer.extend(_rows(100, offset=500))
    state.state_dict()  # blocks written, checkpoint.pt not replaced
    back = _block_buffer(1000)
    ckpt.restore({"rb": ReplayBufferState(back, directory=tmp_path / "blocks", block_rows=100)})
    assert len(back) == 150
    torch.testing.assert_close(back.storage[:150]["obs"], rb.storage[:150]["obs"])
    # and the unfinished save's files are gone once the old checkpoint is restored
    assert len(list((tmp_path / "blocks").glob("block*.pt"))) == 2


def test_a_missing_block_is_named(tmp_path):
    from torchrl_ndi.training import ReplayBufferState

    rb = _block_buffer(1000)
    rb.extend(_rows(150))
    ckpt = Checkpointer(tmp_path / "ckpt.pt")
    ckpt.save({"rb": ReplayBufferState(rb, directory=tmp_path / "blocks", block_rows=100)})
    next((tmp_path / "blocks").glob("block00001*.pt")).unlink()
    with pytest.raises(ValueError, match=r"^The replay-buffer block .*block00001.* is missing"):
        ckpt.restore({"rb": ReplayBufferState(_block_buffer(1000), directory=tmp_path / "blocks", block_rows=100)})


def test_light_copy_without_replay_buffer_restores_the_rest(tmp_path):
    net = torch.nn.Linear(2, 2)
    ckpt = Checkpointer(tmp_path / "full.pt")
    ckpt.save({"net": net, "replay_buffer": torch.nn.Linear(500, 500)}, frames=7)
    light = Checkpointer(ckpt.copy_without(tmp_path / "light.pt", {"replay_buffer"}))
    assert light.path.stat().st_size < ckpt.path.stat().st_size / 10
    other, buffer = torch.nn.Linear(2, 2), torch.nn.Linear(500, 500)
    before = buffer.weight.clone()
    assert light.restore({"net": other, "replay_buffer": buffer}, optional={"replay_buffer"})["frames"] == 7
    torch.testing.assert_close(other.weight, net.weight)
    assert torch.equal(buffer.weight, before)  # absent: left as it was
    with pytest.raises(KeyError, match="replay_buffer"):
        light.restore({"net": other, "replay_buffer": buffer})


def test_one_standardizer_everywhere_and_files_saved_before_it_still_load():
    """Issue 18, item 2: density, MI critic and state-action MLP each compose the one Standardizer."""
    from torchrl_ndi.agents import StateActionMLP
    from torchrl_ndi.density import MADE
    from torchrl_ndi.nn import Standardizer
    from torchrl_ndi.transforms import GaussianKernelCritic

    for module in (MADE(3, 1, hidden_sizes=(8,)), GaussianKernelCritic(3),
                   StateActionMLP(3, 1, out_features=1, hidden_sizes=(8,))):
        assert isinstance(module.standardizer, Standardizer)
        legacy = {k.replace("standardizer.", ""): v for k, v in module.state_dict().items()}
        legacy["loc"] = torch.full_like(legacy["loc"], 2.0)  # as written by the older layout
        module.load_state_dict(legacy)
        assert torch.equal(module.loc, torch.full_like(module.loc, 2.0))
