"""SAC's losses computed in one pass of plain tensor code, optionally with bfloat16 matmuls."""
from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torch import nn
from torchrl.modules import MLP
from torchrl.objectives import AUTO_LOSS_MASK_KEYS, SACLoss
from torchrl.objectives.value import TD0Estimator

from torchrl_ndi.nn.matmul_dtype import MatmulDtypeChoice
from torchrl_ndi.nn.tanh_normal import flatten_layers, tanh_normal_actor_parts, tanh_normal_rsample

__all__ = ["FusedSACLoss"]

_FALLBACK = "TorchRL's SACLoss (make_sac_loss(..., implementation='torchrl'))"


def _key(name: str, leaf: str) -> tuple[str, ...]:
    return (*name.split("."), leaf)


def batched_linear(h: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None, dtype: torch.dtype) -> torch.Tensor:
    """``h @ weight^T + bias``, batched over the leading dimension, computed in ``dtype``.

    ``h`` is ``[G, N, in]``, ``weight`` ``[G, out, in]``, ``bias`` ``[G, out]`` or ``None``: ``G``
    stacked linear layers (a Q-ensemble, or ``K`` seeds' layers) as one ``baddbmm``.
    """
    weight = weight.to(dtype).transpose(-1, -2)
    h = h.to(dtype)
    return torch.bmm(h, weight) if bias is None else torch.baddbmm(bias.to(dtype).unsqueeze(-2), h, weight)


def q_network_input(tensordict: TensorDictBase, action: torch.Tensor, in_keys: Sequence[NestedKey],
                    action_key: NestedKey) -> torch.Tensor:
    """A Q-network's input: its ``in_keys`` read from ``tensordict``, in order, with ``action`` for the action key."""
    return torch.cat([action if key == action_key else tensordict.get(key) for key in in_keys], -1)


def clamped_temperature(log_alpha: torch.Tensor, min_log_alpha: float | None, max_log_alpha: float | None) -> torch.Tensor:
    """SAC's temperature ``exp(log_alpha)`` (no gradient), ``log_alpha`` first clamped in place as SACLoss does."""
    if min_log_alpha is not None or max_log_alpha is not None:
        log_alpha.data.clamp_(min_log_alpha, max_log_alpha)
    with torch.no_grad():
        return log_alpha.exp()


class FusedSACLoss(SACLoss):
    """TorchRL's :class:`~torchrl.objectives.SACLoss` (v2), computed as one fused pass of tensor code.

    The losses are those of ``SACLoss`` -- same parameters, target parameters, temperature,
    keys and output entries (``loss_actor``, ``loss_qvalue``, ``loss_alpha``, ``alpha``,
    ``entropy``, and the ``td_error`` priority written to the batch) -- and the same random
    draws: with the same torch seed both give the same numbers to float32 rounding. What
    changes is how they are computed:

    * the actor's pass on ``s_{t+1}`` (for the target) runs without a graph, so the backward
      covers the ``B`` rows of ``s_t`` only (a concatenated pass over both spent half its
      backward on rows whose gradient is zero);
    * the Q-ensemble runs as batched matmuls (``baddbmm``) over its stacked parameters,
      without ``vmap`` or tensordict traffic;
    * the tanh-Gaussian sample and its log-probability are written out in closed form;
    * optionally, the matmuls of the input and hidden layers run in ``matmul_dtype``
      (``torch.bfloat16``), with float32 output layers, parameters, optimiser state, losses and
      targets (mixed precision). The output layers stay in float32 because a bfloat16 Q-value
      keeps 8 significant bits: at a Q of 300 that is a step of 1-2, the size of a reward, which
      TD learning cannot afford.

    It is the fast path of NDI's SAC phase (Kim et al., "Imitation with Neural Density Models",
    NeurIPS 2021) and of the SAC-based baselines: ``benchmarks/results/sac_throughput.md``
    measures it, and ``tests/test_fast_path.py`` checks it against ``SACLoss``.

    Supported networks: an actor whose backbone is a chain of ``nn.Linear`` layers and
    parameter-free modules ending in a
    :class:`~tensordict.nn.NormalParamExtractor`, with a :class:`~torchrl.modules.TanhNormal`
    distribution (as :func:`~torchrl_ndi.agents.make_sac_actor` builds), and a Q-network that
    is a torchrl :class:`~torchrl.modules.MLP` over its ``in_keys`` (as
    :func:`~torchrl_ndi.agents.make_sac_qvalue` builds); a TD(0) value estimator. Anything else
    raises a ``ValueError`` that says to use ``SACLoss``.

    Args:
        actor_network: the tanh-Gaussian actor.
        qvalue_network: the Q-network (duplicated ``num_qvalue_nets`` times, as in SACLoss).

    Keyword Args:
        matmul_dtype: dtype of the matmuls, ``torch.float32`` (default) or ``torch.bfloat16``;
            ``None`` for :func:`~torchrl_ndi.agents.default_matmul_dtype` of the parameters' device.
            bfloat16 is opt-in: it learned Hopper-v5 far more slowly at real horizons (issue 15).
        **kwargs: every other :class:`~torchrl.objectives.SACLoss` keyword.

    Examples:
        >>> import torch
        >>> from torchrl.envs import GymEnv
        >>> from torchrl_ndi.agents import make_sac_actor, make_sac_qvalue
        >>> from torchrl_ndi.objectives import FusedSACLoss
        >>> env = GymEnv("Pendulum-v1")
        >>> o, a = env.observation_spec["observation"], env.action_spec
        >>> loss = FusedSACLoss(make_sac_actor(o, a, hidden_sizes=(8,)), make_sac_qvalue(o, a, hidden_sizes=(8,)),
        ...                     action_spec=a, matmul_dtype=torch.float32)
        >>> loss.make_value_estimator(gamma=0.99)
        >>> out = loss(env.rollout(4).reshape(-1))
        >>> sorted(out.keys())
        ['alpha', 'entropy', 'loss_actor', 'loss_alpha', 'loss_qvalue']
    """

    def __init__(self, actor_network, qvalue_network, *, matmul_dtype: torch.dtype | str | None = torch.float32, **kwargs) -> None:
        if kwargs.get("value_network") is not None:
            raise ValueError("FusedSACLoss implements SAC v2 (no value network); drop value_network or use SACLoss.")
        if kwargs.get("skip_done_states"):
            raise ValueError("FusedSACLoss does not implement skip_done_states=True; use SACLoss.")
        super().__init__(actor_network, qvalue_network, **kwargs)
        self._matmul_dtype = MatmulDtypeChoice(matmul_dtype)
        self._parse_actor()
        self._parse_qvalue()

    # ---- network structure ------------------------------------------------------------------
    def _parse_actor(self) -> None:
        parts = tanh_normal_actor_parts(self.actor_network, fallback=_FALLBACK)
        self._actor_in_key = parts.observation_key
        self._actor_layers = [(_key(f"{parts.backbone_name}.{n}", "weight") if isinstance(m, nn.Linear) else None, m)
                              for n, m in parts.layers]
        self._actor_output_key = [key for key, _ in self._actor_layers if key is not None][-1]
        affine = parts.affine()
        self._has_affine = affine is not None
        if affine is not None:
            self.register_buffer("_action_mid", affine[0], persistent=False)
            self.register_buffer("_action_half", affine[1], persistent=False)

    def _parse_qvalue(self) -> None:
        q = self.qvalue_network
        mlp = getattr(q, "module", None)
        if not isinstance(mlp, MLP):
            raise ValueError("FusedSACLoss needs a Q-network whose module is a torchrl MLP (it concatenates the "
                             f"in_keys {list(q.in_keys)}); use {_FALLBACK}.")
        self._q_in_keys = list(q.in_keys)
        self._q_layers = [(_key(f"module.{n}", "weight") if isinstance(m, nn.Linear) else None, m)
                          for n, m in flatten_layers(mlp, "", "Q-network", _FALLBACK)]
        self._q_output_key = [key for key, _ in self._q_layers if key is not None][-1]

    @property
    def matmul_dtype(self) -> torch.dtype:
        """The dtype the matmuls run in."""
        return self._matmul_dtype.on(self.log_alpha.device)

    # ---- the networks as tensor code --------------------------------------------------------
    def _actor_loc_scale(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        params = self.actor_network_params
        h = x
        for key, layer in self._actor_layers[:-1]:
            if key is None:
                h = layer(h)
            else:
                dt = torch.float32 if key == self._actor_output_key else self.matmul_dtype
                bias = params.get((*key[:-1], "bias"), None)
                h = nn.functional.linear(h.to(dt), params.get(key).to(dt), None if bias is None else bias.to(dt))
        return self._actor_layers[-1][1](h.float())

    def _qvalues(self, inputs: torch.Tensor, params: TensorDictBase) -> torch.Tensor:
        """``[num_qvalue_nets, B]`` Q-values of ``inputs`` (``[B, in]``) under stacked ``params``."""
        h = inputs.unsqueeze(0).expand(self.num_qvalue_nets, *inputs.shape)
        for key, layer in self._q_layers:
            if key is None:
                h = layer(h)
                continue
            dt = torch.float32 if key == self._q_output_key else self.matmul_dtype
            h = batched_linear(h, params.get(key), params.get((*key[:-1], "bias"), None), dt)
        return h.float().squeeze(-1)

    def _q_input(self, tensordict: TensorDictBase, action: torch.Tensor) -> torch.Tensor:
        return q_network_input(tensordict, action, self._q_in_keys, self.tensor_keys.action)

    def _sample(self, loc: torch.Tensor, scale: torch.Tensor, noise: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        affine = (self._action_mid, self._action_half) if self._has_affine else None
        return tanh_normal_rsample(loc, scale, noise, affine)

    # ---- SACLoss's conventions, on its public attributes only ----------------------------------
    def _current_alpha(self) -> torch.Tensor:
        return clamped_temperature(self.log_alpha, self.min_log_alpha, self.max_log_alpha)

    def _temperature_loss(self, log_prob: torch.Tensor) -> torch.Tensor:
        """``-log_alpha (log pi + target_entropy)``; zeros without a target entropy (a fixed temperature)."""
        if self.target_entropy is None:
            return torch.zeros_like(log_prob)
        return -self.log_alpha * (log_prob + self.target_entropy)

    def _priority_weights(self, tensordict: TensorDictBase) -> torch.Tensor | None:
        """Importance weights of a prioritised replay buffer, where the loss uses them."""
        if self.use_prioritized_weights not in (True, "auto"):
            return None
        weights = tensordict.get(self.tensor_keys.priority_weight, None)
        return None if weights is None else weights.reshape(-1)

    def _reduce(self, loss: torch.Tensor, weights: torch.Tensor | None) -> torch.Tensor:
        """``reduction`` over the batch: ``mean`` (weighted: ``sum(w l) / sum(w)``), ``sum`` or ``none``."""
        if weights is not None:
            if self.reduction == "mean":
                return (loss * weights).sum() / weights.sum()
            loss = loss * weights
        if self.reduction == "mean":
            return loss.mean()
        if self.reduction == "sum":
            return loss.sum()
        return loss

    @staticmethod
    def _refuse_loss_masks(tensordict: TensorDictBase) -> None:
        for key in AUTO_LOSS_MASK_KEYS:
            if tensordict.get(key, None) is not None:
                raise ValueError(f"The batch holds the loss mask {key!r}, which FusedSACLoss does not apply (SACLoss "
                                 f"does); drop it from the batch, or use {_FALLBACK}.")

    # ---- the loss -------------------------------------------------------------------------------
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        self._refuse_loss_masks(tensordict)
        estimator = self.value_estimator
        if not isinstance(estimator, TD0Estimator):
            raise ValueError(f"FusedSACLoss implements the TD(0) target; got {type(estimator).__name__}. "
                             "Call make_value_estimator() with the default, or use SACLoss.")
        keys = self.tensor_keys
        obs = tensordict.get(self._actor_in_key)
        next_td = tensordict.get("next")
        next_obs = next_td.get(self._actor_in_key)
        b = obs.shape[0]
        if obs.ndim != 2:
            raise ValueError(f"FusedSACLoss takes a flat batch [B, D] of transitions, got observations of shape "
                             f"{tuple(obs.shape)}; reshape(-1) the batch first.")
        with torch.no_grad():  # the target's actor pass: no graph, so the backward covers the B current rows only
            next_loc, next_scale = self._actor_loc_scale(next_obs)
        loc, scale = self._actor_loc_scale(obs)
        # the same draws as SACLoss: the next actions' noise first (target), then the current ones (actor)
        noise_next = torch.empty_like(next_loc).normal_()
        noise = torch.empty_like(loc).normal_()
        action_pi, log_prob = self._sample(loc, scale, noise)
        alpha = self._current_alpha()

        with torch.no_grad():
            next_action, next_log_prob = self._sample(next_loc, next_scale, noise_next)
            next_q = self._qvalues(self._q_input(next_td, next_action), self.target_qvalue_network_params)
            next_value = (next_q - alpha * next_log_prob).min(0)[0]
            reward = next_td.get(keys.reward).reshape(b)
            not_terminated = (~next_td.get(keys.terminated).reshape(b)).to(reward.dtype)
            target = reward + estimator.gamma * not_terminated * next_value

        td_error = self._qvalues(self._q_input(tensordict, tensordict.get(keys.action)),
                                 self.qvalue_network_params) - target
        min_q_pi = self._qvalues(self._q_input(tensordict, action_pi), self.qvalue_network_params.detach()).min(0)[0]

        weights = self._priority_weights(tensordict)
        loss_actor = self._reduce(alpha * log_prob - min_q_pi, weights)
        loss_qvalue = self._reduce(td_error.pow(2).sum(0), weights)
        loss_alpha = self._reduce(self._temperature_loss(log_prob.detach()), weights)
        tensordict.set(keys.priority, td_error.abs().detach().max(0)[0])
        out = TensorDict({"loss_actor": loss_actor, "loss_qvalue": loss_qvalue, "loss_alpha": loss_alpha,
                          "alpha": alpha, "entropy": -log_prob.detach().mean()}, batch_size=[])
        return out
