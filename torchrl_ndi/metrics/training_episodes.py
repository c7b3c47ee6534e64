"""Lengths and env returns of the episodes that a collector finished during training."""
from __future__ import annotations

from tensordict import TensorDictBase
from tensordict.utils import NestedKey

__all__ = ["TrainingEpisodes"]


class TrainingEpisodes:
    """Running length and env return of the training episodes, reported as they end.

    The deterministic evaluation shows what the policy's mean action does every
    ``eval.interval`` frames. The episodes that the stochastic policy collects, which fill the
    replay buffer, can behave differently: on Hopper-v5 an imitator that stands still at
    evaluation may still fall in most of its training episodes, or the reverse. This monitor
    follows every collected episode across batch boundaries and, for each batch in which
    episodes ended, gives their mean length and mean env return (the environment's own reward,
    which an imitator such as NDI, Kim et al., NeurIPS 2021, never trains on; its imitation
    reward is computed at sample time). It reads only ``done`` and ``reward`` and draws no random
    numbers, so a run's course does not change.

    The collected batch's last dimension is time; leading dimensions are separate environments
    (a lock-step run's ``[K, n]`` batches: one row per seed, see :meth:`update_rows`). A run
    resumed from a checkpoint starts its collector on fresh episodes, so a new monitor (counts at
    0) is the right state after a resume: there is nothing to checkpoint.

    Keyword Args:
        done_key: where an episode's end is read. Default ``("next", "done")``.
        reward_key: the env reward summed into the return. Default ``("next", "reward")``.
        prefix: put before each metric's name. Default ``"train/"``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.metrics import TrainingEpisodes
        >>> episodes = TrainingEpisodes()
        >>> def batch(done):  # three steps of reward 1
        ...     return TensorDict({"next": {"done": torch.tensor(done).unsqueeze(-1),
        ...                                 "reward": torch.ones(3, 1)}}, batch_size=[3])
        >>> episodes.update(batch([False, False, False]))  # no episode ended yet
        {}
        >>> episodes.update(batch([False, True, False]))  # one episode of 5 steps ended
        {'train/episode_length': 5.0, 'train/episode_return': 5.0, 'train/episodes': 1.0}
    """

    def __init__(self, *, done_key: NestedKey = ("next", "done"), reward_key: NestedKey = ("next", "reward"),
                 prefix: str = "train/") -> None:
        self.done_key = done_key
        self.reward_key = reward_key
        self.prefix = prefix
        self._length: list[int] | None = None
        self._return: list[float] | None = None

    def update(self, data: TensorDictBase) -> dict[str, float]:
        """Counts a single run's batch (batch shape ``[T]``); returns the metrics of the episodes that ended in it.

        Returns ``{}`` when no episode ended, else ``episode_length`` and ``episode_return`` (means over
        the ended episodes) and ``episodes`` (how many ended), each under ``prefix``.
        """
        if data.batch_dims != 1:
            raise ValueError(f"TrainingEpisodes.update takes a single run's batch of shape [T]; got batch shape "
                             f"{tuple(data.batch_size)}. For one row per environment ([K, T]) use update_rows.")
        return self.update_rows(data.unsqueeze(0))[0]

    def update_rows(self, data: TensorDictBase) -> list[dict[str, float]]:
        """Counts a ``[K, T]`` batch, one environment per row; returns each row's metrics as :meth:`update` does."""
        if data.batch_dims != 2:
            raise ValueError(f"TrainingEpisodes.update_rows takes a batch of shape [K, T] (one environment per row); "
                             f"got batch shape {tuple(data.batch_size)}.")
        rows, steps = data.batch_size
        done = self._per_step(data, self.done_key, rows, steps)
        reward = self._per_step(data, self.reward_key, rows, steps)
        if self._length is None:
            self._length, self._return = [0] * rows, [0.0] * rows
        elif len(self._length) != rows:
            raise ValueError(f"TrainingEpisodes counted {len(self._length)} environments so far but this batch has "
                             f"{rows} rows; use one monitor per collector.")
        out = []
        for row in range(rows):
            lengths, returns = [], []
            for step_done, step_reward in zip(done[row], reward[row]):
                self._length[row] += 1
                self._return[row] += float(step_reward)
                if step_done:
                    lengths.append(self._length[row])
                    returns.append(self._return[row])
                    self._length[row], self._return[row] = 0, 0.0
            out.append({} if not lengths else {
                f"{self.prefix}episode_length": sum(lengths) / len(lengths),
                f"{self.prefix}episode_return": sum(returns) / len(returns),
                f"{self.prefix}episodes": float(len(lengths)),
            })
        return out

    @staticmethod
    def _per_step(data: TensorDictBase, key: NestedKey, rows: int, steps: int) -> list[list]:
        """``data[key]`` as host lists ``[K][T]``, refusing an entry with more than one value per step."""
        if key not in data.keys(include_nested=True):
            raise KeyError(f"TrainingEpisodes needs {key!r} in the collected batch; its keys are "
                           f"{sorted(map(str, data.keys(include_nested=True, leaves_only=True)))}.")
        value = data.get(key)
        if value.numel() != rows * steps:
            raise ValueError(f"TrainingEpisodes reads one {key!r} value per step; got shape {tuple(value.shape)} "
                             f"for a batch of {rows} x {steps} steps.")
        return value.reshape(rows, steps).tolist()  # host values: they are logged
