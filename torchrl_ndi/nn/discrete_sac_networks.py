"""The networks of a discrete-action SAC agent (Room World's learner; its loss is in :mod:`torchrl_ndi.agents.discrete_sac`)."""
from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import TensorSpec
from torchrl.modules import MLP, OneHotCategorical, ProbabilisticActor

from torchrl_ndi.nn.standardizer import Standardizer

__all__ = ["make_discrete_sac_actor", "make_discrete_sac_qvalue"]


def _dims(observation_spec: TensorSpec, action_spec: TensorSpec) -> tuple[int, int]:
    n = getattr(action_spec.space, "n", None)
    if n is None:
        raise ValueError(f"A discrete SAC agent needs a discrete (one-hot) action spec, got {type(action_spec).__name__}.")
    return int(observation_spec.shape[-1]), int(n)


def _trunk(obs_dim: int, out: int, hidden_sizes, standardizer: Standardizer | None, device) -> nn.Module:
    layers = [] if standardizer is None else [standardizer.to(device)]
    return nn.Sequential(*layers, MLP(in_features=obs_dim, out_features=out, num_cells=list(hidden_sizes),
                                      activation_class=nn.ReLU, device=device))


def make_discrete_sac_actor(
    observation_spec: TensorSpec,
    action_spec: TensorSpec,
    *,
    hidden_sizes: tuple[int, ...] = (64, 64),
    observation_standardizer: Standardizer | None = None,
    device: torch.device | str | None = None,
) -> ProbabilisticActor:
    """A categorical policy ``observation -> one-hot action`` (logits from an MLP).

    Examples:
        >>> from torchrl_ndi.agents import make_discrete_sac_actor
        >>> from torchrl_ndi.envs import ROOM_WORLD_ID, make_env
        >>> env = make_env(ROOM_WORLD_ID)
        >>> actor = make_discrete_sac_actor(env.observation_spec["observation"], env.action_spec)
        >>> actor(env.reset())["action"].sum().item()
        1
    """
    obs_dim, n = _dims(observation_spec, action_spec)
    module = TensorDictModule(_trunk(obs_dim, n, hidden_sizes, observation_standardizer, device),
                              in_keys=["observation"], out_keys=["logits"])
    return ProbabilisticActor(module, in_keys=["logits"], out_keys=["action"], spec=action_spec,
                              distribution_class=OneHotCategorical, return_log_prob=False)


def make_discrete_sac_qvalue(
    observation_spec: TensorSpec,
    action_spec: TensorSpec,
    *,
    hidden_sizes: tuple[int, ...] = (64, 64),
    observation_standardizer: Standardizer | None = None,
    device: torch.device | str | None = None,
) -> TensorDictModule:
    """Q-values of every action, ``observation -> action_value [n]``."""
    obs_dim, n = _dims(observation_spec, action_spec)
    return TensorDictModule(_trunk(obs_dim, n, hidden_sizes, observation_standardizer, device),
                            in_keys=["observation"], out_keys=["action_value"])
