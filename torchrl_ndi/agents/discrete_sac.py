"""A discrete-action SAC loss (TorchRL's ``DiscreteSACLoss``): Room World's entropy-regularised learner."""
from __future__ import annotations

from tensordict.nn import TensorDictModule
from torchrl.data import TensorSpec
from torchrl.modules import ProbabilisticActor
from torchrl.objectives import DiscreteSACLoss, SoftUpdate

__all__ = ["make_discrete_sac_loss"]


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
