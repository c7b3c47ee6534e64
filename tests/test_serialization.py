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
