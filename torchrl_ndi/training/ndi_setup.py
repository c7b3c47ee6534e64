"""NDI's phase 1 and its phase-2 reward, built from a script's ``density`` and ``reward`` config blocks."""
from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.transforms import Compose

from torchrl_ndi.density import DensityModel, load_density, save_density
from torchrl_ndi.metrics.reward_diagnostic import RewardDiagnostic, diagnose_reward
from torchrl_ndi.nn.critics import AdaptiveKernelCritic, GaussianKernelCritic, LearnedCritic, MICritic
from torchrl_ndi.training.density_fitting import fit_density, make_density_loss
from torchrl_ndi.transforms import DensityReward, DensityRewardShape, MIReward, OccupancyEntropyReward, ndi_reward

__all__ = ["density_from_config", "diagnose_ndi_reward", "mi_critic_from_config", "ndi_reward_from_config"]


def density_from_config(density: Mapping[str, Any], demonstrations: TensorDictBase, *, path: str | os.PathLike,
                        seed: int, progress: bool = False, device: torch.device | str = "cpu") -> DensityModel:
    """Phase 1 of NDI: the density ``q(s, a)`` of the expert's pairs, fitted once and kept at ``path``.

    MADE by maximum likelihood, or the EBM by sliced score matching (Kim et al., NeurIPS 2021,
    appendix B) or, with ``density.dsm_noise``, denoising score matching, as ``density.model`` says, with the block's sizes, rate, epochs, batch and
    validation share (``examples/config/ndi_sac.yaml`` documents each). If ``path`` exists (a
    resumed run) the saved model is loaded instead of fitted again.
    """
    path = Path(path)
    if path.exists():
        return load_density(path, map_location=device)
    obs_dim, act_dim = demonstrations["observation"].shape[-1], demonstrations["action"].shape[-1]
    loss = make_density_loss(density["model"], obs_dim, act_dim, hidden_sizes=density["hidden_sizes"],
                             num_components=density["num_components"], spectral_norm=density["spectral_norm"],
                             ssm_variant=density["ssm_variant"], dsm_noise=density.get("dsm_noise"), device=device)
    # .get: the configs of runs started before min_updates existed lack it (they fitted by epochs alone)
    fit_density(loss, demonstrations, epochs=density["epochs"], min_updates=density.get("min_updates", 0),
                batch_size=density["batch_size"], lr=density["lr"],
                validation_fraction=density["validation_fraction"], seed=seed, progress=progress)
    save_density(loss.density, path)
    return loss.density


def mi_critic_from_config(reward: Mapping[str, Any], demonstrations: TensorDictBase, *,
                          device: torch.device | str = "cpu") -> MICritic:
    """The MI term's critic on consecutive states (``reward.critic``), standardised by the expert's states.

    ``fixed``: a Gaussian kernel of ``reward.bandwidth`` state standard deviations; ``adaptive``:
    the kernel at the NWJ optimum of the policy's recent transitions; ``learned``: a network
    trained on the NWJ bound (the script steps its optimiser).
    """
    obs_dim = demonstrations["observation"].shape[-1]
    kind = reward["critic"]
    if kind == "fixed":
        critic = GaussianKernelCritic(obs_dim, bandwidth=reward["bandwidth"])
    elif kind == "adaptive":
        critic = AdaptiveKernelCritic(obs_dim)
    elif kind == "learned":
        critic = LearnedCritic(obs_dim)
    else:
        raise ValueError(f"reward.critic must be 'fixed', 'adaptive' or 'learned', got {kind!r}.")
    critic = critic.to(device)
    critic.fit_standardization(demonstrations["observation"])
    return critic


def ndi_reward_from_config(reward: Mapping[str, Any], density: DensityModel, critic: MICritic,
                           demonstrations: TensorDictBase, *, gamma: float, random_transitions: TensorDictBase,
                           seed: int) -> tuple[Compose, DensityRewardShape]:
    """NDI's phase-2 reward ``shape(log q) + lambda_f r_f`` with absorbing states, from the ``reward`` block.

    The map ``log q -> reward`` comes from robust statistics of the expert's own ``log q``
    (``reward.shape=log``: the paper's literal, floored ``log q``;
    ``log_standardized``: that ``log q`` in the expert's robust spread; ``log_soft_floor``: the same with
    a ``-log`` slope below its floor); a fall's reward also reads
    ``random_transitions``, a uniform random policy's pairs, where an untrained learner is
    (``docs/source/design.rst``). Returns the :func:`~torchrl_ndi.transforms.ndi_reward`
    transform and the shape.
    """
    shape = DensityRewardShape.from_demonstrations(
        density, demonstrations, kind=reward["shape"], floor_quantile=reward["floor_quantile"],
        floor_margin=reward["floor_margin"], scale=reward["scale"], spread_noise=reward["spread_noise"],
        # .get: the configs of runs started before the option existed lack it
        ceiling_quantile=reward.get("ceiling_quantile"),
        absorbing=reward["absorbing_reward"], absorbing_quantile=reward["absorbing_quantile"],
        random_transitions=random_transitions, seed=seed)
    transform = ndi_reward(density, critic, lambda_f=reward["lambda_f"], gamma=gamma, reward_shape=shape,
                           absorbing_states=reward["absorbing_states"], absorbing_relative=reward["absorbing_relative"],
                           mi_marginals=reward["mi_marginals"],
                           # .get: the configs of runs started before the option existed lack it
                           mi_standardization=reward.get("mi_standardization", "auto"),
                           cache_density_reward=reward["cache_density"],
                           # .get: the configs of runs started before the option existed lack it
                           occupancy_entropy=reward.get("occupancy_entropy", 0.0),
                           expert_states=demonstrations["observation"])
    return transform, shape


def diagnose_ndi_reward(reward: Mapping[str, Any], transform: Compose, shape: DensityRewardShape,
                        demonstrations: TensorDictBase, env: EnvBase, *, random_transitions: TensorDictBase,
                        seed: int) -> RewardDiagnostic:
    """:func:`~torchrl_ndi.metrics.diagnose_reward` on every part of an NDI reward built by
    :func:`ndi_reward_from_config`: the density reward's ranking with its floor and, when the ``reward``
    block turns them on, a fall's absorbing reward, the MI term (``lambda_f > 0``) and the occupancy
    entropy term (``occupancy_entropy > 0``), each measured on the expert's and the random policy's
    transitions as their own marginals.
    """
    def part(kind):
        return next((t for t in transform if isinstance(t, kind)), None)

    density, mi, entropy = part(DensityReward), part(MIReward), part(OccupancyEntropyReward)
    if density is None:
        raise ValueError(f"diagnose_ndi_reward needs the DensityReward of an NDI reward; got {transform}.")
    return diagnose_reward(
        density.reward, demonstrations, env, floor=shape.floor,
        absorbing=shape.absorbing if reward["absorbing_states"] else None, random_transitions=random_transitions,
        seed=seed, mi_reward=mi.reward if mi is not None and reward["lambda_f"] > 0 else None,
        entropy_reward=entropy.reward if entropy is not None and entropy.weight > 0 else None)
