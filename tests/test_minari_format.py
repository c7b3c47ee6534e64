"""Minari datasets as a demonstration source: written locally by the test, never downloaded."""
import json
import warnings

import pytest
import torch

pytest.importorskip("minari")

from torchrl_ndi.data import load_minari_demonstrations, save_minari_dataset, select_trajectories  # noqa: E402
from torchrl_ndi.data.minari_format import torchrl_reads_local_minari  # noqa: E402
from torchrl_ndi.envs import POINT_REACH_ID  # noqa: E402
from torchrl_ndi.experts import export_minari, expert_demonstrations, load_shipped_demonstrations  # noqa: E402

COMPARED = ("observation", "action", "trajectory", ("next", "observation"), ("next", "reward"),
            ("next", "terminated"))


@pytest.fixture(scope="module")
def demos():
    return expert_demonstrations(POINT_REACH_ID, num_trajectories=4, seed=0)


@pytest.fixture(scope="module")
def root(tmp_path_factory, demos):
    root = tmp_path_factory.mktemp("minari")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # Minari's advice on missing author e-mail etc.
        save_minari_dataset(demos, "pointreach/expert-v0", root=root, env_id=POINT_REACH_ID, author="tests")
    return root


def _renumbered(data):
    """Trajectory ids as 0, 1, ... in order of appearance (a Minari episode's number)."""
    ids = data["trajectory"]
    order = torch.unique_consecutive(ids)
    out = data.clone()
    out["trajectory"] = (ids.unsqueeze(-1) == order).float().argmax(-1)
    return out


def test_round_trip_through_minari_is_exact(root, demos):
    data, meta = load_minari_demonstrations("pointreach/expert-v0", root=root, reader="minari")
    assert meta["env_id"] == POINT_REACH_ID and meta["reader"] == "minari" and meta["total_episodes"] == 4
    expected = _renumbered(demos)
    assert data.shape == demos.shape
    for key in COMPARED:
        assert torch.equal(data[key], expected[key].to(data[key].dtype)), key
    # a PointReach episode ends at its time limit: Minari marks its last step truncated, ours did not terminate
    assert data["next", "truncated"].sum() == 4 and not data["next", "terminated"].any()
    assert torch.equal(data["next", "done"], data["next", "truncated"])
    assert data["observation"].dtype == torch.float32


def test_torchrl_reader_is_checked_against_minari(root):
    if torchrl_reads_local_minari():
        data, meta = load_minari_demonstrations("pointreach/expert-v0", root=root, reader="torchrl")
        assert meta["reader"] == "torchrl" and data.shape[0] == 200
    else:  # TorchRL 0.15 returns zeros for a local dataset: refused, and auto picks Minari's reader
        with pytest.raises(ValueError, match="reader='minari'"):
            load_minari_demonstrations("pointreach/expert-v0", root=root, reader="torchrl")
        _, meta = load_minari_demonstrations("pointreach/expert-v0", root=root)
        assert meta["reader"] == "minari"


def test_minari_source_in_expert_demonstrations(root, demos):
    one = expert_demonstrations(POINT_REACH_ID, num_trajectories=2, seed=3, source="minari",
                                dataset_id="pointreach/expert-v0", path=root)
    assert one["trajectory"].unique().numel() == 2
    full, _ = load_minari_demonstrations("pointreach/expert-v0", root=root)
    assert torch.equal(one["observation"], select_trajectories(full, 2, seed=3)["observation"])
    # auto picks Minari when a dataset id is given
    auto = expert_demonstrations(POINT_REACH_ID, num_trajectories=2, seed=3, dataset_id="pointreach/expert-v0",
                                 path=root)
    assert torch.equal(auto["action"], one["action"])
    with pytest.raises(ValueError, match="not of 'Hopper-v5'"):
        expert_demonstrations("Hopper-v5", num_trajectories=1, seed=0, source="minari",
                              dataset_id="pointreach/expert-v0", path=root)
    with pytest.raises(ValueError, match="needs dataset_id"):
        expert_demonstrations(POINT_REACH_ID, num_trajectories=1, seed=0, source="minari")
    with pytest.raises(ValueError, match="source must be one of"):
        expert_demonstrations(POINT_REACH_ID, num_trajectories=1, seed=0, source="d4rl")


def test_missing_dataset_is_an_error_not_a_download(root):
    with pytest.raises(FileNotFoundError, match="Nothing is downloaded"):
        load_minari_demonstrations("mujoco/hopper/expert-v0", root=root)
    with pytest.raises(ValueError, match="reader must be one of"):
        load_minari_demonstrations("pointreach/expert-v0", root=root, reader="h5py")


def test_bad_data_is_refused(tmp_path, root, demos):
    with pytest.raises(FileExistsError, match="exists already"):
        save_minari_dataset(demos, "pointreach/expert-v0", root=root)
    shuffled = demos[torch.randperm(demos.shape[0], generator=torch.Generator().manual_seed(0))]
    with pytest.raises(ValueError, match="not contiguous|does not chain"):
        save_minari_dataset(shuffled, "pointreach/shuffled-v0", root=tmp_path)
    no_reward = demos.exclude(("next", "reward"))
    with pytest.raises(ValueError, match="reward"):
        save_minari_dataset(no_reward, "pointreach/noreward-v0", root=tmp_path)
    assert not (tmp_path / "pointreach").exists() or not any((tmp_path / "pointreach").iterdir())
    # a dataset holding NaN is refused on reading, with the key named
    bad = demos.clone()
    bad["observation"][3, 0] = float("nan")
    bad["next", "observation"][2, 0] = float("nan")  # keep the chain intact
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        with pytest.raises(ValueError, match="NaN"):
            save_minari_dataset(bad, "pointreach/nan-v0", root=tmp_path)


def test_shipped_expert_exports_as_minari(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        folder = export_minari("InvertedPendulum-v5", root=tmp_path)
    meta = json.loads((folder / "data" / "metadata.json").read_text())
    assert meta["total_episodes"] == 25 and meta["dataset_id"] == "torchrl-ndi/invertedpendulum-v5/expert-v0"
    data, info = load_minari_demonstrations("torchrl-ndi/invertedpendulum-v5/expert-v0", root=tmp_path)
    shipped = _renumbered(load_shipped_demonstrations("InvertedPendulum-v5", num_trajectories=25, seed=0))
    assert info["env_id"] == "InvertedPendulum-v5"
    for key in COMPARED:
        assert torch.equal(data[key], shipped[key].to(data[key].dtype)), key
