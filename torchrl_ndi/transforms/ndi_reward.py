"""The full NDI reward ``log q(s, a) + lambda_f r_f`` with absorbing states, as one Compose."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey
from torchrl.envs.transforms import Compose

from torchrl_ndi.density.base import DensityModel
from torchrl_ndi.transforms.absorbing import AbsorbingStateReward
from torchrl_ndi.nn.critics import MICritic
from torchrl_ndi.transforms.density_reward import DensityReward
from torchrl_ndi.transforms.mi_reward import MIMarginals, MIReward, MIStandardization
from torchrl_ndi.transforms.occupancy_entropy_reward import OccupancyEntropyReward
from torchrl_ndi.transforms.reward_shape import DensityRewardShape, RewardShape, expert_log_probs

__all__ = ["ndi_reward", "density_reward_floor"]


@torch.no_grad()
def density_reward_floor(
    density: DensityModel,
    demonstrations: TensorDictBase,
    *,
    margin: float,
    quantile: float = 0.01,
    observation_key: NestedKey = "observation",
    action_key: NestedKey = "action",
) -> float:
    """The ``quantile`` of ``log q`` over the expert's own pairs minus ``margin`` nats.

    The floor of the paper's literal reward (:attr:`RewardShape.LOG
    <torchrl_ndi.transforms.RewardShape>`): the lower clip of ``log q`` and the absorbing
    state's reward. A low quantile rather than the minimum: the lowest expert pair is often an
    outlier (the first step of an episode, measured in issue 15 at -504 against a median of 21
    and a 1 % quantile of -11), and a floor set by it made a fall cost about ``floor / (1 - gamma)``,
    -51,500. ``quantile=0`` gives the minimum.

    Keyword Args:
        margin: nats below the quantile.
        quantile: in ``[0, 0.5]``. Default ``0.01``.
        observation_key, action_key: where the demonstrations hold ``s`` and ``a`` (a loss's
            ``set_keys`` names).
    """
    if margin < 0:
        raise ValueError(f"margin must be >= 0, got {margin}.")
    log_q = expert_log_probs(density, demonstrations, observation_key=observation_key, action_key=action_key)
    return DensityRewardShape.from_log_probs(log_q, kind=RewardShape.LOG, floor_quantile=quantile,
                                             floor_margin=margin).floor


def ndi_reward(
    density: DensityModel,
    critic: MICritic,
    *,
    lambda_f: float = 0.005,
    gamma: float = 0.99,
    reward_shape: DensityRewardShape | None = None,
    reward_floor: float | None = None,
    absorbing_states: bool = True,
    absorbing_relative: bool = True,
    mi_marginals: MIMarginals | str = MIMarginals.RECENT,
    mi_standardization: MIStandardization | str = MIStandardization.AUTO,
    cache_density_reward: bool = True,
    occupancy_entropy: float = 0.0,
    expert_states: torch.Tensor | None = None,
) -> Compose:
    """``Compose(DensityReward, MIReward[, OccupancyEntropyReward][, AbsorbingStateReward])``: the reward of NDI's phase 2.

    The SAC reward of Kim et al. (NeurIPS 2021, Sec. 3) is
    ``log q(s_t, a_t) + lambda_pi r_pi + lambda_f r_f``; ``r_pi`` is SAC's own entropy
    bonus, so this transform writes ``shape(log q) + lambda_f r_f`` to ``("next", "reward")``,
    where ``shape`` is a :class:`~torchrl_ndi.transforms.DensityRewardShape` (the robust shape
    by default in ``examples/ndi_sac.py``; the paper's literal, floored ``log q`` with
    ``RewardShape.LOG`` or ``reward_floor``).

    Args:
        density: the fitted density model.
        critic: the MI critic.

    Keyword Args:
        lambda_f: MI reward weight (paper: ``0.005``).
        gamma: discount, the same as SAC's.
        reward_shape: the map ``log q -> reward``
            (:meth:`DensityRewardShape.from_demonstrations
            <torchrl_ndi.transforms.DensityRewardShape.from_demonstrations>`); its ``absorbing``
            is the absorbing state's reward (rewards are clipped at it only when it is the floor).
            Give it or ``reward_floor``, not both.
        reward_floor: the raw ``log q`` clipped below at this value, which is also the
            absorbing-state reward (see :func:`density_reward_floor`); ``None`` for no clip.
        absorbing_states: add :class:`~torchrl_ndi.transforms.AbsorbingStateReward` (needs
            ``reward_shape`` or ``reward_floor``).
        absorbing_relative: rewards measured from the absorbing reward, the absorbing state
            worth 0 (``relative`` of :class:`~torchrl_ndi.transforms.AbsorbingStateReward`: the
            same policy, every value shifted by one constant, values that start near 0 on tasks
            an untrained policy falls in). Default ``True``.
        mi_marginals: where the MI term's marginals come from (:class:`~torchrl_ndi.transforms.MIMarginals`).
        mi_standardization: in which units the MI critic measures states
            (:class:`~torchrl_ndi.transforms.MIStandardization`): ``"auto"`` (default) is the
            policy's own spread for a kernel critic; ``"critic"`` the critic's fitted units (the
            expert's, from ``critic.fit_standardization(expert_states)``).
        cache_density_reward: on a replay buffer, compute ``log q`` once per transition when it
            is written (stored at ``("next", "density_reward")``) rather than at every sample;
            the MI term, a statistic of the sampled batch, is always computed at sample time.
            Default ``True``: the same rewards, at about 1/256 of the density's cost with batch
            256 (``benchmarks/results/sac_throughput.md``).
        occupancy_entropy: the weight, in nats against ``log q``'s, of the state-occupancy entropy
            measured by nearest neighbours (:class:`~torchrl_ndi.transforms.OccupancyEntropyReward`,
            in the reward's units by ``reward_shape.reward_per_nat``), added beside the SAELBO's MI
            term. Default ``0``: the paper's reward (the SAELBO alone). Needs ``expert_states``.
        expert_states: the expert's states, ``[N, D]``: the entropy term's units and its zero.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.density import MADE
        >>> from torchrl_ndi.transforms import GaussianKernelCritic, ndi_reward
        >>> t = ndi_reward(MADE(3, 1, hidden_sizes=(8, 8)), GaussianKernelCritic(3), reward_floor=-100.0)
        >>> [type(x).__name__ for x in t]
        ['DensityReward', 'MIReward', 'AbsorbingStateReward']
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.transforms import DensityRewardShape
        >>> demos = TensorDict(observation=torch.randn(64, 3), action=torch.randn(64, 1), batch_size=[64])
        >>> density = MADE(3, 1, hidden_sizes=(8, 8))
        >>> t = ndi_reward(density, GaussianKernelCritic(3),
        ...                reward_shape=DensityRewardShape.from_demonstrations(density, demos, absorbing="perturbed"))
        >>> [type(x).__name__ for x in t]
        ['DensityReward', 'MIReward', 'AbsorbingStateReward']
    """
    if reward_shape is not None and reward_floor is not None:
        raise ValueError("Give reward_shape (its floor is the absorbing reward) or reward_floor, not both.")
    parts = [
        DensityReward(density, clip_min=reward_floor, shape=reward_shape,
                      cache_key=("next", "density_reward") if cache_density_reward else None),
        MIReward(critic, lambda_f=lambda_f, gamma=gamma, marginals=mi_marginals, standardization=mi_standardization),
    ]
    if occupancy_entropy > 0:
        if expert_states is None:
            raise ValueError("occupancy_entropy > 0 measures states against the expert's: pass expert_states "
                             "(the demonstrations' observations).")
        unit = reward_shape.reward_per_nat if reward_shape is not None else 1.0
        parts.append(OccupancyEntropyReward(expert_states.shape[-1], weight=occupancy_entropy,
                                            unit=unit).to(expert_states.device).fit_expert(expert_states))
    if absorbing_states:
        floor = reward_shape.absorbing if reward_shape is not None else reward_floor
        clip = reward_shape is None or reward_shape.absorbing_is_floor
        if floor is None:
            raise ValueError(
                "absorbing_states=True needs the absorbing state's reward: pass reward_shape="
                "DensityRewardShape.from_demonstrations(density, demonstrations, random_transitions="
                "random_policy_transitions(env)) or a reward_floor from "
                "density_reward_floor(density, demonstrations, margin=...)."
            )
        # an absorbing reward above the floor is not a clip: states worse than a fall stay sloped
        parts.append(AbsorbingStateReward(floor, gamma=gamma, floor=clip, relative=absorbing_relative))
    return Compose(*parts)
