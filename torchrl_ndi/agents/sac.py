"""SAC's loss and target updater for the actor and critics of :mod:`torchrl_ndi.nn.sac_networks`."""
from __future__ import annotations

import torch
from torchrl.data import TensorSpec
from torchrl.modules import ProbabilisticActor, ValueOperator
from torchrl.objectives import SACLoss, SoftUpdate

from torchrl_ndi.nn.matmul_dtype import parse_matmul_dtype
from torchrl_ndi.objectives.fused_sac import FusedSACLoss

__all__ = ["make_sac_loss"]


def make_sac_loss(
    actor: ProbabilisticActor,
    qvalue: ValueOperator,
    *,
    gamma: float = 0.99,
    tau: float = 0.005,
    alpha_init: float = 1.0,
    target_entropy: str | float = "auto",
    action_spec: TensorSpec | None = None,
    implementation: str = "fused",
    matmul_dtype: torch.dtype | str | None = "float32",
) -> tuple[SACLoss, SoftUpdate]:
    """SAC's loss (v2: two Q-nets, no V-net) and its target updater.

    The entropy temperature is learned (``fixed_alpha=False``) towards ``target_entropy``
    (``"auto"``: minus the action size), as in SAC and in the paper's MaxOccEntRL phase.

    Keyword Args:
        gamma, tau, alpha_init, target_entropy, action_spec: as in TorchRL's ``SACLoss``.
        implementation: ``"fused"`` (default): :class:`~torchrl_ndi.objectives.FusedSACLoss`,
            the same losses computed as one pass of tensor code (faster per update; measured
            on the :doc:`/performance` page); ``"torchrl"``:
            TorchRL's :class:`~torchrl.objectives.SACLoss` itself (any network structure).
        matmul_dtype: for ``"fused"``: ``"float32"`` (default), ``"bfloat16"``, or
            ``None``/``"auto"`` (bfloat16 where the device multiplies it natively, see
            :func:`~torchrl_ndi.agents.default_matmul_dtype`). float32 is the default because
            bfloat16 matmuls, faster per update, learned Hopper-v5 far more slowly at 100k-300k
            env steps (issue 15; ``benchmarks/results/learner_vs_sb3/``). For ``"torchrl"``
            it must be ``"float32"``, ``"auto"`` or ``None``: that loss runs in the parameters' dtype.

    Examples:
        >>> from torchrl.envs import GymEnv
        >>> from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
        >>> env = GymEnv("Pendulum-v1")
        >>> o, a = env.observation_spec["observation"], env.action_spec
        >>> loss, _ = make_sac_loss(make_sac_actor(o, a), make_sac_qvalue(o, a), action_spec=a,
        ...                         matmul_dtype="float32")
        >>> type(loss).__name__
        'FusedSACLoss'
    """
    if implementation not in ("fused", "torchrl"):
        raise ValueError(f"implementation must be 'fused' or 'torchrl', got {implementation!r}.")
    kwargs = {}
    if implementation == "fused":
        kwargs["matmul_dtype"] = parse_matmul_dtype(matmul_dtype)
    elif matmul_dtype not in (None, "auto", "float32", torch.float32):
        raise ValueError(f"matmul_dtype={matmul_dtype!r} is only used by implementation='fused'; TorchRL's "
                         "SACLoss runs in the parameters' dtype.")
    loss = (FusedSACLoss if implementation == "fused" else SACLoss)(
        actor_network=actor,
        qvalue_network=qvalue,
        num_qvalue_nets=2,
        loss_function="l2",
        alpha_init=alpha_init,
        target_entropy=target_entropy,
        action_spec=action_spec,
        delay_qvalue=True,
        fixed_alpha=False,
        **kwargs,
    )
    loss.make_value_estimator(gamma=gamma)
    return loss, SoftUpdate(loss, tau=tau)
