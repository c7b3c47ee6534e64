"""A discrete-action SAC agent (TorchRL's ``DiscreteSACLoss``): Room World's entropy-regularised learner."""
from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.data import TensorSpec
from torchrl.modules import MLP, OneHotCategorical, ProbabilisticActor
from torchrl.objectives import DiscreteSACLoss, SoftUpdate

from torchrl_ndi.nn import Standardizer

__all__ = ["make_discrete_sac_actor", "make_discrete_sac_qvalue", "make_discrete_sac_loss"]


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


def make_discrete_sac_loss(
    actor: ProbabilisticActor,
    qvalue: TensorDictModule,
    action_spec: TensorSpec,
    *,
    gamma: float = 0.99,
    tau: float = 0.005,
    target_entropy_weight: float = 0.98,
    fixed_alpha: float | None = None,
) -> tuple[DiscreteSACLoss, SoftUpdate]:
    """TorchRL's :class:`~torchrl.objectives.DiscreteSACLoss` (Christodoulou, 2019) with a learned temperature.

    The temperature is learned towards ``target_entropy_weight * log(n_actions)``, TorchRL's
    default (``0.98`` of the uniform policy's entropy), so with no reward the policy
    maximises its entropy, the ``lambda_f = 0`` arm of the paper's Table 4. ``fixed_alpha``
    fixes it instead: ``1.0`` weighs entropy and reward as the SAELBO does
    (``H(pi) + lambda_f * MI term``).
    """
    n = int(action_spec.space.n)
    if fixed_alpha is not None and fixed_alpha <= 0:
        raise ValueError(f"fixed_alpha must be > 0 or None, got {fixed_alpha}.")
    loss = DiscreteSACLoss(actor, qvalue, action_space=action_spec, num_actions=n, num_qvalue_nets=2,
                           loss_function="l2", target_entropy_weight=target_entropy_weight, delay_qvalue=True,
                           fixed_alpha=fixed_alpha is not None,
                           alpha_init=1.0 if fixed_alpha is None else float(fixed_alpha))
    loss.make_value_estimator(gamma=gamma)
    return loss, SoftUpdate(loss, tau=tau)
