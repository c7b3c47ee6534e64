"""The SAC actor and critics (networks only) used by NDI and by the SAC-based baselines."""
from __future__ import annotations

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import TensorSpec
from torchrl.envs.utils import ExplorationType
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator

from torchrl_ndi.nn.standardizer import Standardizer

__all__ = ["make_sac_actor", "make_sac_qvalue"]


def _flat_dim(spec: TensorSpec, name: str) -> int:
    if len(spec.shape) < 1:
        raise ValueError(f"The {name} spec must have at least one dimension, got shape {tuple(spec.shape)}.")
    return int(spec.shape[-1])


def make_sac_actor(
    observation_spec: TensorSpec,
    action_spec: TensorSpec,
    *,
    hidden_sizes: tuple[int, ...] = (256, 256),
    observation_key: str = "observation",
    observation_standardizer: Standardizer | None = None,
    device: torch.device | str | None = None,
) -> ProbabilisticActor:
    """A tanh-Gaussian SAC policy ``observation -> action`` (Haarnoja et al., 2018 defaults).

    Two ReLU layers of 256 units output the location and (softplus) scale of a Gaussian
    squashed by tanh into the action bounds. Deterministic evaluation
    (``ExplorationType.DETERMINISTIC``) takes the squashed mean.

    Args:
        observation_spec: spec of the observation entry.
        action_spec: bounded spec of the action.

    Keyword Args:
        hidden_sizes: hidden layer widths. Default ``(256, 256)``.
        observation_key: where the policy reads its input. Default ``"observation"``.
        observation_standardizer: a :class:`~torchrl_ndi.agents.Standardizer` applied to
            the observation first (BC uses the expert's statistics); ``None`` for none.
        device: device of the parameters.

    Examples:
        >>> from torchrl.envs import GymEnv
        >>> from torchrl_ndi.agents import make_sac_actor
        >>> env = GymEnv("Pendulum-v1")
        >>> actor = make_sac_actor(env.observation_spec["observation"], env.action_spec, hidden_sizes=(32, 32))
        >>> actor(env.reset())["action"].shape
        torch.Size([1])
    """
    obs_dim, act_dim = _flat_dim(observation_spec, "observation"), _flat_dim(action_spec, "action")
    layers = [] if observation_standardizer is None else [observation_standardizer.to(device)]
    net = nn.Sequential(
        *layers,
        MLP(in_features=obs_dim, out_features=2 * act_dim, num_cells=list(hidden_sizes),
            activation_class=nn.ReLU, device=device),
        NormalParamExtractor(scale_mapping="biased_softplus_1.0", scale_lb=1e-4),
    )
    module = TensorDictModule(net, in_keys=[observation_key], out_keys=["loc", "scale"])
    space = action_spec.space
    return ProbabilisticActor(
        module,
        in_keys=["loc", "scale"],
        spec=action_spec,
        distribution_class=TanhNormal,
        distribution_kwargs={
            "low": torch.as_tensor(space.low, device=device),
            "high": torch.as_tensor(space.high, device=device),
            "tanh_loc": False,
        },
        default_interaction_type=ExplorationType.RANDOM,
        return_log_prob=False,
    )


def make_sac_qvalue(
    observation_spec: TensorSpec,
    action_spec: TensorSpec,
    *,
    hidden_sizes: tuple[int, ...] = (256, 256),
    observation_key: str = "observation",
    layer_norm: bool = False,
    device: torch.device | str | None = None,
) -> ValueOperator:
    """A Q-network ``(observation, action) -> state_action_value`` (two ReLU layers of 256).

    Keyword Args:
        hidden_sizes: hidden layer widths.
        observation_key: the observation entry it reads beside ``"action"``.
        layer_norm: a parameter-free LayerNorm after each hidden layer (before the ReLU). It
            bounds the features a Q-value is read from, which curbs the over-estimation of
            actions the data never tried, the failure of off-policy learning from fixed data
            such as expert transitions (RLPD, Ball et al., 2023, uses it for the same reason).
            Parameter-free so that :class:`~torchrl_ndi.objectives.FusedSACLoss` runs it as is.
        device: where the parameters live.
    """
    obs_dim, act_dim = _flat_dim(observation_spec, "observation"), _flat_dim(action_spec, "action")
    norm = ({"norm_class": nn.LayerNorm,
             "norm_kwargs": [{"normalized_shape": int(h), "elementwise_affine": False} for h in hidden_sizes]}
            if layer_norm else {})
    net = MLP(in_features=obs_dim + act_dim, out_features=1, num_cells=list(hidden_sizes),
              activation_class=nn.ReLU, device=device, **norm)
    return ValueOperator(net, in_keys=[observation_key, "action"])
