"""The SAC actor and critics used by NDI and by the SAC-based baselines."""
from __future__ import annotations

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.data import TensorSpec
from torchrl.envs.utils import ExplorationType
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import SACLoss, SoftUpdate

from torchrl_ndi.agents.matmul_dtype import parse_matmul_dtype
from torchrl_ndi.nn import Standardizer

__all__ = ["make_sac_actor", "make_sac_qvalue", "make_sac_loss"]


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
            the same losses computed as one pass of tensor code (in the NDI loop of
            ``benchmarks/results/sac_throughput.md``, 1.3x the env steps per second in float32 and
            1.6x with bfloat16 matmuls); ``"torchrl"``:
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
    from torchrl_ndi.objectives.fused_sac import FusedSACLoss  # here: objectives imports agents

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
