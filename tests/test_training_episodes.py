"""TrainingEpisodes: the collected episodes' lengths and env returns, across batch boundaries."""
from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from torchrl_ndi.metrics import TrainingEpisodes


def _batch(done, reward):
    done, reward = torch.tensor(done), torch.tensor(reward, dtype=torch.float32)
    return TensorDict({"next": {"done": done.unsqueeze(-1), "reward": reward.unsqueeze(-1)}},
                      batch_size=done.shape)


def test_an_episode_spanning_batches_is_counted_whole():
    episodes = TrainingEpisodes()
    assert episodes.update(_batch([False, False], [1.0, 2.0])) == {}
    # the first episode ends at the second step of this batch (4 steps, return 1+2+3+4), a second one starts
    out = episodes.update(_batch([False, True, False], [3.0, 4.0, 5.0]))
    assert out == {"train/episode_length": 4.0, "train/episode_return": 10.0, "train/episodes": 1.0}
    # two episodes end in one batch: the one begun above (1 + 2 steps) and a 1-step one; their means
    out = episodes.update(_batch([False, True, True], [-1.0, 0.5, 7.0]))
    assert out == {"train/episode_length": 2.0, "train/episode_return": pytest.approx((5.0 - 1.0 + 0.5 + 7.0) / 2),
                   "train/episodes": 2.0}


def test_rows_are_separate_environments():
    episodes = TrainingEpisodes(prefix="x/")
    rows = episodes.update_rows(_batch([[False, True], [False, False]], [[1.0, 1.0], [2.0, 2.0]]))
    assert rows == [{"x/episode_length": 2.0, "x/episode_return": 2.0, "x/episodes": 1.0}, {}]
    rows = episodes.update_rows(_batch([[True, False], [True, False]], [[1.0, 1.0], [2.0, 2.0]]))
    assert rows[0]["x/episode_length"] == 1.0 and rows[1]["x/episode_length"] == 3.0
    assert rows[1]["x/episode_return"] == 6.0


def test_bad_batches_are_refused():
    episodes = TrainingEpisodes()
    with pytest.raises(ValueError, match="update_rows"):
        episodes.update(_batch([[False, True]], [[1.0, 1.0]]))
    with pytest.raises(ValueError, match=r"shape \[K, T\]"):
        episodes.update_rows(_batch([False], [1.0]))
    episodes.update_rows(_batch([[False], [False]], [[1.0], [1.0]]))
    with pytest.raises(ValueError, match="one monitor per collector"):
        episodes.update_rows(_batch([[False]], [[1.0]]))
    with pytest.raises(KeyError, match="reward"):
        TrainingEpisodes().update(TensorDict({"next": {"done": torch.zeros(2, 1, dtype=torch.bool)}}, batch_size=[2]))
    two_values = TensorDict({"next": {"done": torch.zeros(2, 1, dtype=torch.bool), "reward": torch.zeros(2, 2)}},
                            batch_size=[2])
    with pytest.raises(ValueError, match="one"):
        TrainingEpisodes().update(two_values)
