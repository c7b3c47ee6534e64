"""RED's support reward ``exp(-sigma ||f_hat(s, a) - f(s, a)||^2)``."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_ndi.nn.state_action_mlp import StateActionMLP
from torchrl_ndi.transforms.reward_term import RewardMode, RewardTermTransform

__all__ = ["SupportReward", "median_sigma"]


@torch.no_grad()
def median_sigma(predictor: StateActionMLP, target: StateActionMLP, observation, action) -> float:
    """``1 / median ||f_hat - f||^2`` over the given (expert) pairs: the median heuristic.

    The public RED code hand-sets ``sigma`` per task; this rule gives the median expert
    pair the reward ``exp(-1)`` and pairs whose error is ten times larger about ``exp(-10)``,
    whatever the scale of the networks' outputs.
    """
    error = (predictor(observation, action) - target(observation, action)).pow(2).sum(-1)
    median = error.median().item()
    if not median > 0:
        raise ValueError("The predictor matches the target exactly on every pair; sigma cannot be set from it.")
    return 1.0 / median


class SupportReward(RewardTermTransform):
    """Writes RED's reward ``exp(-sigma ||f_hat(s_t, a_t) - f(s_t, a_t)||^2)``, in ``(0, 1]``.

    Random Expert Distillation (Wang et al., ICML 2019): a predictor trained to match a
    frozen random network on expert pairs errs little on the expert's support and much
    off it, so the reward estimates support membership.

    Args:
        predictor: the trained ``f_hat``.
        target: the frozen random ``f``.

    Keyword Args:
        sigma: the reward's sharpness (see :func:`median_sigma`).
        observation_key, action_key: where ``s_t`` and ``a_t`` are read.
        out_key: the reward entry inside ``"next"``. Default ``"reward"``.
        mode: :class:`~torchrl_ndi.transforms.RewardMode`. Default ``"replace"``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.agents import StateActionMLP
        >>> from torchrl_ndi.transforms import SupportReward
        >>> f, f_hat = StateActionMLP(3, 1, out_features=4), StateActionMLP(3, 1, out_features=4)
        >>> batch = TensorDict(observation=torch.randn(4, 3), action=torch.randn(4, 1),
        ...                    next=TensorDict(reward=torch.zeros(4, 1), batch_size=[4]), batch_size=[4])
        >>> r = SupportReward(f_hat, f, sigma=1.0)(batch)["next", "reward"]
        >>> bool(((r > 0) & (r <= 1)).all())
        True
    """

    min_reward = 0.0

    def __init__(
        self,
        predictor: StateActionMLP,
        target: StateActionMLP,
        *,
        sigma: float,
        observation_key: NestedKey = "observation",
        action_key: NestedKey = "action",
        out_key: NestedKey = "reward",
        mode: RewardMode | str = RewardMode.REPLACE,
    ) -> None:
        if not sigma > 0:
            raise ValueError(f"sigma must be > 0, got {sigma}.")
        super().__init__(in_keys=[observation_key, action_key], out_key=out_key, mode=mode)
        self.predictor = predictor
        self.target = target.requires_grad_(False)
        self.sigma = float(sigma)

    def term(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> torch.Tensor:
        obs, act = self.read(tensordict, self.in_keys[0]), self.read(tensordict, self.in_keys[1])
        with torch.no_grad():
            error = (self.predictor(obs, act) - self.target(obs, act)).pow(2).sum(-1, keepdim=True)
        return torch.exp(-self.sigma * error)
