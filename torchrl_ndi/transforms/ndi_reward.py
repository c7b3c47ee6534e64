"""The full NDI reward ``log q(s, a) + lambda_f r_f`` with absorbing states, as one Compose."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.envs.transforms import Compose

from torchrl_ndi.density.base import DensityModel
from torchrl_ndi.transforms.absorbing import AbsorbingStateReward
from torchrl_ndi.transforms.critics import MICritic
from torchrl_ndi.transforms.density_reward import DensityReward
from torchrl_ndi.transforms.mi_reward import MIReward

__all__ = ["ndi_reward", "density_reward_floor"]


@torch.no_grad()
def density_reward_floor(density: DensityModel, demonstrations: TensorDictBase, *, margin: float) -> float:
    """``min log q`` over the expert's own pairs minus ``margin`` nats.

    Used as the lower clip of the density reward and as the absorbing-state reward: a
    state-action pair ``margin`` nats less likely than anything the expert did is
    already as bad as it gets, and falling is no better than that.
    """
    if margin < 0:
        raise ValueError(f"margin must be >= 0, got {margin}.")
    log_q = density.log_prob(demonstrations["observation"], demonstrations["action"])
    return float(log_q.min()) - float(margin)


def ndi_reward(
    density: DensityModel,
    critic: MICritic,
    *,
    lambda_f: float = 0.005,
    gamma: float = 0.99,
    reward_floor: float | None = None,
    absorbing_states: bool = True,
    cache_density_reward: bool = True,
) -> Compose:
    """``Compose(DensityReward, MIReward[, AbsorbingStateReward])``: the reward of NDI's phase 2.

    The SAC reward of Kim et al. (NeurIPS 2021, Sec. 3) is
    ``log q(s_t, a_t) + lambda_pi r_pi + lambda_f r_f``; ``r_pi`` is SAC's own entropy
    bonus, so this transform writes ``log q + lambda_f r_f`` to ``("next", "reward")``.

    Args:
        density: the fitted density model.
        critic: the MI critic.

    Keyword Args:
        lambda_f: MI reward weight (paper: ``0.005``).
        gamma: discount, the same as SAC's.
        reward_floor: lower clip of ``log q`` and absorbing-state reward
            (see :func:`density_reward_floor`); ``None`` for no clip.
        absorbing_states: add :class:`~torchrl_ndi.transforms.AbsorbingStateReward` (needs
            ``reward_floor``).
        cache_density_reward: on a replay buffer, compute ``log q`` once per transition when it
            is written (stored at ``("next", "density_reward")``) rather than at every sample;
            the MI term, a statistic of the sampled batch, is always computed at sample time.
            Default ``True``: the same rewards, at about 1/256 of the density's cost with batch
            256 (``benchmarks/results/sac_throughput.md``).

    Examples:
        >>> from torchrl_ndi.density import MADE
        >>> from torchrl_ndi.transforms import GaussianKernelCritic, ndi_reward
        >>> t = ndi_reward(MADE(3, 1, hidden_sizes=(8, 8)), GaussianKernelCritic(3), reward_floor=-100.0)
        >>> [type(x).__name__ for x in t]
        ['DensityReward', 'MIReward', 'AbsorbingStateReward']
    """
    parts = [
        DensityReward(density, clip_min=reward_floor,
                      cache_key=("next", "density_reward") if cache_density_reward else None),
        MIReward(critic, lambda_f=lambda_f, gamma=gamma),
    ]
    if absorbing_states:
        if reward_floor is None:
            raise ValueError(
                "absorbing_states=True needs a reward_floor (the absorbing state's reward); compute "
                "one with density_reward_floor(density, demonstrations, margin=...)."
            )
        parts.append(AbsorbingStateReward(reward_floor, gamma=gamma))
    return Compose(*parts)
