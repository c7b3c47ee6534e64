"""The NDI density reward ``log q(s, a)`` as a TorchRL transform."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_ndi.density.base import DensityModel
from torchrl_ndi.transforms.reward_shape import DensityRewardShape
from torchrl_ndi.transforms.reward_term import RewardMode, RewardTermTransform

__all__ = ["DensityReward"]


class DensityReward(RewardTermTransform):
    """Writes ``scale * shape(log q(s_t, a_t))`` (or ``scale * clip(log q)``) as the reward of each transition.

    The imitation reward of Neural Density Imitation (Kim et al., "Imitation with
    Neural Density Models", NeurIPS 2021): phase 2 maximises
    ``E[log q(s, a)]`` plus the occupancy-entropy terms. The density model is frozen
    by this transform (put in eval mode, ``requires_grad=False`` on its parameters) and
    the reward is computed under ``torch.no_grad``.

    It works the three TorchRL ways:

    * on a replay buffer (``ReplayBuffer(transform=...)``): rewards are computed at
      sample time from the stored, raw ``(observation, action)``, and the stored data stays
      the env's; with ``cache_key`` each transition's ``log q`` is computed once, when it is
      written, and stored beside it (the density is frozen, so it cannot go stale);
    * on a :class:`~torchrl.envs.TransformedEnv`: ``_step`` reads the action of step ``t``
      and writes ``("next", out_key)``; the reward spec is updated;
    * inside :class:`~torchrl.envs.Compose`, e.g. followed by
      :class:`~torchrl_ndi.transforms.MIReward` in mode ``"add"``.

    Args:
        density: a fitted :class:`~torchrl_ndi.density.DensityModel`.

    Keyword Args:
        observation_key: where ``s_t`` is read. Default ``"observation"``.
        action_key: where ``a_t`` is read. Default ``"action"``.
        out_key: the reward entry, inside ``"next"``, written by this transform. Default
            ``"reward"`` (which SACLoss reads).
        mode: :class:`~torchrl_ndi.transforms.RewardMode` -- ``"replace"`` (default, pure
            imitation) or ``"add"`` (add to the env reward already at ``out_key``).
        scale: multiplies the (shaped or clipped) log-density. Default ``1.0``.
        shape: a :class:`~torchrl_ndi.transforms.DensityRewardShape` fitted on the expert's
            ``log q`` (NDI's default is its robust shape; see
            :class:`~torchrl_ndi.transforms.RewardShape`); ``None`` (default) for the raw
            ``log q`` with ``clip_min``/``clip_max``, which must be left unset with a shape.
        clip_min: lower clip of ``log q`` before scaling; ``None`` for none. Clipping keeps
            far-off-support states from producing rewards of -1e3 and lower, which destabilise
            the critic; see :class:`~torchrl_ndi.transforms.AbsorbingStateReward` for why the
            floor matters with early termination.
        clip_max: upper clip of ``log q``; ``None`` for none.
        cache_key: on a replay buffer, store each transition's term here when it is written
            and reuse it at sample time (the density is frozen, so it never goes stale; see
            :class:`~torchrl_ndi.transforms.RewardTermTransform`). ``None`` (default) computes
            it at sample time.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.density import MADE
        >>> from torchrl_ndi.transforms import DensityReward
        >>> t = DensityReward(MADE(3, 1, hidden_sizes=(8, 8)), clip_min=-50.0)
        >>> batch = TensorDict(observation=torch.randn(4, 3), action=torch.randn(4, 1),
        ...                    next=TensorDict(reward=torch.zeros(4, 1), batch_size=[4]), batch_size=[4])
        >>> t(batch)["next", "reward"].shape
        torch.Size([4, 1])
    """

    per_transition = True

    def __init__(
        self,
        density: DensityModel,
        *,
        observation_key: NestedKey = "observation",
        action_key: NestedKey = "action",
        out_key: NestedKey = "reward",
        mode: RewardMode | str = RewardMode.REPLACE,
        scale: float = 1.0,
        clip_min: float | None = None,
        clip_max: float | None = None,
        shape: DensityRewardShape | None = None,
        cache_key: NestedKey | None = None,
    ) -> None:
        if not isinstance(density, DensityModel):
            raise TypeError(f"density must be a DensityModel, got {type(density).__name__}.")
        if clip_min is not None and clip_max is not None and clip_min >= clip_max:
            raise ValueError(f"clip_min ({clip_min}) must be below clip_max ({clip_max}).")
        if shape is not None and not isinstance(shape, DensityRewardShape):
            raise TypeError(f"shape must be a DensityRewardShape, got {type(shape).__name__}.")
        if shape is not None and (clip_min is not None or clip_max is not None):
            raise ValueError("Give either a shape (its floor is the clip) or clip_min/clip_max, not both.")
        super().__init__(in_keys=[observation_key, action_key], out_key=out_key, mode=mode, cache_key=cache_key)
        self.density = density.requires_grad_(False)
        self.density.eval()
        self.scale = float(scale)
        self.clip_min = clip_min
        self.clip_max = clip_max
        self.shape = shape

    def reward(self, observation: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """The reward term for raw pairs, shape ``[..., 1]``."""
        with torch.no_grad():
            log_q = self.density.log_prob(observation, action)
        if self.shape is not None:
            log_q = self.shape(log_q)
        elif self.clip_min is not None or self.clip_max is not None:
            log_q = log_q.clamp(self.clip_min, self.clip_max)
        return (self.scale * log_q).unsqueeze(-1)

    def term(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> torch.Tensor:
        return self.reward(self.read(tensordict, self.in_keys[0]), self.read(tensordict, self.in_keys[1]))

    def extra_repr(self) -> str:
        if self.shape is not None:
            return f"mode={self.mode.value}, scale={self.scale}, shape={self.shape.kind.value}"
        return f"mode={self.mode.value}, scale={self.scale}, clip=({self.clip_min}, {self.clip_max})"
