"""ValueDICE's saddle-point loss (Kostrikov, Nachum & Tompson, ICLR 2020), one of the paper's baselines."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import dispatch
from tensordict.utils import NestedKey
from torch import nn
from torchrl.modules import ProbabilisticActor
from torchrl.objectives import LossModule

from torchrl_ndi.objectives.gradient_penalty import interpolated_gradient_penalty
from torchrl_ndi.objectives.state_action_loss import read_loss_input

__all__ = ["ValueDICELoss", "orthogonal_regularization"]

_EPS = float(np.finfo(np.float32).eps)


class _ReverseGradient(torch.autograd.Function):
    """Identity forward, negated gradient backward: the actor ascends what nu descends."""

    @staticmethod
    def forward(ctx, x):
        return x.view_as(x)

    @staticmethod
    def backward(ctx, grad):
        return -grad


def orthogonal_regularization(module: nn.Module, coef: float) -> torch.Tensor:
    """``coef * sum_W ||W W^T * (1 - I)||_F^2`` over the ``nn.Linear`` layers of ``module``.

    The orthogonal regulariser of Brock et al. (2019, Eq. 3) that ValueDICE's public code puts
    on its actor (coefficient ``1e-4``). ``W W^T`` is the Gram matrix of the output units.

    Examples:
        >>> import torch
        >>> from torchrl_ndi.objectives import orthogonal_regularization
        >>> layer = torch.nn.Linear(4, 4)
        >>> torch.nn.init.orthogonal_(layer.weight)
        Parameter containing:...
        >>> bool(orthogonal_regularization(layer, 1e-4) < 1e-10)
        True
    """
    return _gram_penalty([m for m in module.modules() if isinstance(m, nn.Linear)], coef, type(module).__name__)


def _gram_penalty(layers: list[nn.Linear], coef: float, owner: str) -> torch.Tensor:
    if not layers:
        raise ValueError(f"{owner} has no nn.Linear layer to regularise.")
    terms = []
    for layer in layers:
        gram = layer.weight @ layer.weight.T
        off_diagonal = gram - torch.diag_embed(gram.diagonal())  # = gram * (1 - I), exactly, without building I
        terms.append(off_diagonal.square().sum())
    return coef * torch.stack(terms).sum()


class ValueDICELoss(LossModule):
    """ValueDICE: imitation as ``min_pi max_nu`` of a Donsker-Varadhan bound on ``KL(d_pi || d_E)``.

    ValueDICE (Kostrikov et al., ICLR 2020) is the off-policy, reward-free baseline of Kim et
    al. (NeurIPS 2021, Tables 2 and 9). With ``x = (s, a)``, ``x' = (s', a' ~ pi(s'))`` and
    the Bellman residual ``diff(x, s') = nu(x) - gamma nu(x')``, the objective (Eq. 13 of
    Kostrikov et al. with replay regularisation, written as in their public code) is

    ``J = log E_mix[exp(diff)] - [(1 - rr) (1 - gamma) E_E[nu(s, pi(s))] + rr E_R[diff]]``

    where ``E_mix`` mixes expert transitions (weight ``1 - rr``) and replay transitions
    (weight ``rr``, the *replay regularisation*), and the expert states stand for the
    initial states. ``nu`` minimises ``J + gradient_penalty * GP``; the actor maximises ``J``
    (``pi`` enters through the sampled ``a'`` and the initial actions, reparameterised) and
    pays the orthogonal regulariser. The actor's actions pass through a gradient reversal,
    so **one backward pass of the sum of the ``loss_*`` entries gives both players their
    gradients** (``nu``: ``dJ/dnu + dGP/dnu``; actor: ``-dJ/dpi + d ortho/dpi``), exactly the
    two gradients of the public code's two tapes, at the cost of one forward pass. The
    log-mean-exp is computed exactly (the public code's ``stop_gradient(softmax) * diff``
    has the same gradient and a different value). There is no entropy term and no critic.

    *Absorbing states* (Kostrikov et al., 2019, as in ValueDICE's code). A ``terminated``
    transition leads to an absorbing state that loops on itself forever. Its ``nu`` is one
    learned scalar ``nu_absorbing`` (the absorbing state is a single point and its action is
    irrelevant, as the public code's zero or random actions there are); the residual of a
    terminated transition is ``nu(x) - gamma nu_absorbing`` and every terminated transition
    brings ``expert_absorbing_transitions`` (expert) or ``replay_absorbing_transitions``
    (replay) self-loops, each with residual ``(1 - gamma) nu_absorbing``, weighted as if those
    samples sat in the buffers (the public code inserts 1 and 10 of them). The gradient
    penalty is taken on the non-absorbing interpolates only.

    The input tensordict holds a replay batch at the root and an equally sized expert batch
    under ``"expert"``, each with ``("next", "observation")`` and ``("next", "terminated")``.
    The public code normalises states with the expert's mean and std before anything sees
    them. Here the networks standardise internally (the actor with a
    :class:`~torchrl_ndi.agents.Standardizer`, ``nu`` as a
    :class:`~torchrl_ndi.agents.StateActionMLP` fitted with ``standardize_action=False``), so
    the policy keeps raw observations like every other method; when ``nu_network`` has a
    ``scale`` buffer, the gradient penalty is taken with respect to its standardised input,
    the public code's units.

    Args:
        nu_network: ``nu(observation, action) -> [N, 1]``, e.g. a
            :class:`~torchrl_ndi.agents.StateActionMLP` with one output (public code: two ReLU
            layers of 256, orthogonal initialisation, no output bias).
        actor_network: the tanh-Gaussian policy, a TorchRL ``ProbabilisticActor``.

    Keyword Args:
        gamma: discount. Default ``0.99``.
        replay_regularization: ``rr`` above, the replay share of both sides. Default ``0.1``
            (the public code's flag; its function default is ``0.05``).
        gradient_penalty: weight of the interpolated gradient penalty on ``nu`` (public code:
            ``10``). ``0`` disables it.
        orthogonal_regularization: coefficient on the actor's layers (public code: ``1e-4``).
        expert_absorbing_transitions: absorbing self-loops per terminated expert transition.
            Default ``1``.
        replay_absorbing_transitions: absorbing self-loops per terminated replay transition.
            Default ``10``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Bounded
        >>> from torchrl_ndi.agents import StateActionMLP, make_sac_actor
        >>> from torchrl_ndi.objectives import ValueDICELoss
        >>> actor = make_sac_actor(Bounded(-1, 1, (3,)), Bounded(-1, 1, (2,)), hidden_sizes=(8,))
        >>> loss = ValueDICELoss(StateActionMLP(3, 2, hidden_sizes=(8,)), actor)
        >>> def batch(n):
        ...     nxt = TensorDict(observation=torch.randn(n, 3), terminated=torch.zeros(n, 1, dtype=torch.bool))
        ...     return TensorDict(observation=torch.randn(n, 3), action=torch.rand(n, 2) * 2 - 1, next=nxt,
        ...                       batch_size=[n])
        >>> td = batch(16); td["expert"] = batch(16)
        >>> out = loss(td)
        >>> sum(v for k, v in out.items() if k.startswith("loss_")).backward()
        >>> sorted(k for k in out.keys() if k.startswith("loss_"))
        ['loss_gradient_penalty', 'loss_orthogonal', 'loss_value_dice']
    """

    @dataclass
    class _AcceptedKeys:
        """Configurable tensordict keys.

        Attributes:
            observation (NestedKey): replay observation. Defaults to ``"observation"``.
            action (NestedKey): replay action. Defaults to ``"action"``.
            next_observation (NestedKey): Defaults to ``("next", "observation")``.
            terminated (NestedKey): Defaults to ``("next", "terminated")``.
            expert_observation (NestedKey): Defaults to ``("expert", "observation")``.
            expert_action (NestedKey): Defaults to ``("expert", "action")``.
            expert_next_observation (NestedKey): Defaults to ``("expert", "next", "observation")``.
            expert_terminated (NestedKey): Defaults to ``("expert", "next", "terminated")``.
        """

        observation: NestedKey = "observation"
        action: NestedKey = "action"
        next_observation: NestedKey = ("next", "observation")
        terminated: NestedKey = ("next", "terminated")
        expert_observation: NestedKey = ("expert", "observation")
        expert_action: NestedKey = ("expert", "action")
        expert_next_observation: NestedKey = ("expert", "next", "observation")
        expert_terminated: NestedKey = ("expert", "next", "terminated")

    default_keys = _AcceptedKeys

    def __init__(
        self,
        nu_network: nn.Module,
        actor_network: ProbabilisticActor,
        *,
        gamma: float = 0.99,
        replay_regularization: float = 0.1,
        gradient_penalty: float = 10.0,
        orthogonal_regularization: float = 1e-4,
        expert_absorbing_transitions: int = 1,
        replay_absorbing_transitions: int = 10,
    ) -> None:
        super().__init__()
        if not 0.0 < gamma < 1.0:
            raise ValueError(f"gamma must be in (0, 1), got {gamma}.")
        if not 0.0 <= replay_regularization < 1.0:
            raise ValueError(f"replay_regularization must be in [0, 1), got {replay_regularization}.")
        for name, value in (("gradient_penalty", gradient_penalty),
                            ("orthogonal_regularization", orthogonal_regularization),
                            ("expert_absorbing_transitions", expert_absorbing_transitions),
                            ("replay_absorbing_transitions", replay_absorbing_transitions)):
            if value < 0:
                raise ValueError(f"{name} must be >= 0, got {value}.")
        if len(actor_network.in_keys) != 1:
            raise ValueError(f"ValueDICELoss expects an actor with one input (the observation), got in_keys "
                             f"{actor_network.in_keys}.")
        self.nu_network = nu_network
        self.actor_network = actor_network
        self._actor_layers = [m for m in actor_network.modules() if isinstance(m, nn.Linear)]
        if not self._actor_layers:
            raise ValueError("ValueDICELoss's actor has no nn.Linear layer for the orthogonal regulariser.")
        self.nu_absorbing = nn.Parameter(torch.zeros(()))
        self.gamma = float(gamma)
        self.replay_regularization = float(replay_regularization)
        self.gradient_penalty = float(gradient_penalty)
        self.orthogonal_coef = float(orthogonal_regularization)
        self.expert_absorbing = int(expert_absorbing_transitions)
        self.replay_absorbing = int(replay_absorbing_transitions)

    def nu_parameters(self) -> list[nn.Parameter]:
        """``nu``'s parameters and ``nu_absorbing``: what the ``nu`` optimiser steps."""
        return [*self.nu_network.parameters(), self.nu_absorbing]

    @property
    def in_keys(self):
        k = self.tensor_keys
        return [k.observation, k.action, k.next_observation, k.terminated, k.expert_observation, k.expert_action,
                k.expert_next_observation, k.expert_terminated]

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass

    def _sample_actions(self, observation: torch.Tensor) -> torch.Tensor:
        td = TensorDict({self.actor_network.in_keys[0]: observation}, batch_size=observation.shape[:-1])
        return self.actor_network.get_dist(td).rsample()

    def _read(self, tensordict: TensorDictBase, prefix: str) -> tuple[torch.Tensor, ...]:
        hint = ("The loss takes a replay batch at the root and an equally sized expert batch under 'expert', "
                "both with ('next', 'observation') and ('next', 'terminated').")
        names = ("observation", "action", "next_observation", "terminated")
        obs, act, next_obs, term = (read_loss_input(self, tensordict, prefix + n, hint=hint) for n in names)
        if obs.ndim != 2 or act.ndim != 2 or next_obs.shape != obs.shape or act.shape[0] != obs.shape[0]:
            raise ValueError(f"ValueDICELoss expects flat batches [N, obs_dim], [N, act_dim] and a next observation "
                             f"of the observation's shape; got {tuple(obs.shape)}, {tuple(act.shape)}, "
                             f"{tuple(next_obs.shape)} for the {prefix or 'replay '}batch. Reshape it with "
                             "batch.reshape(-1).")
        if term.dtype != torch.bool or term.numel() != obs.shape[0]:
            raise ValueError(f"The {prefix or 'replay '}terminated flag must be boolean with one entry per "
                             f"transition, got dtype {term.dtype} and shape {tuple(term.shape)}.")
        return obs, act, next_obs, term.reshape(-1, 1)

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        e_obs, e_act, e_next, e_term = self._read(tensordict, "expert_")
        r_obs, r_act, r_next, r_term = self._read(tensordict, "")
        n = e_obs.shape[0]
        if n == 0:
            raise ValueError("ValueDICELoss got an empty expert batch; is the expert buffer filled?")
        if r_obs.shape[0] != n:
            raise ValueError(f"The expert and replay batches must have the same size (the gradient penalty pairs "
                             f"them), got {n} and {r_obs.shape[0]}.")
        gamma, rr = self.gamma, self.replay_regularization

        # the policy's actions at the initial (expert) states and at both next states, in one pass;
        # the reversal makes the actor ascend J while nu descends it
        sampled = self._sample_actions(torch.cat([e_obs, e_next, r_next]))
        a_init, a_e_next, a_r_next = _ReverseGradient.apply(sampled).split(n)
        nu_init, nu_e, nu_e_next, nu_r, nu_r_next = self.nu_network(
            torch.cat([e_obs, e_obs, e_next, r_obs, r_next]),
            torch.cat([a_init, e_act, a_e_next, r_act, a_r_next]),
        ).split(n)
        nu_abs = self.nu_absorbing
        diff_e = nu_e - gamma * torch.where(e_term, nu_abs, nu_e_next)
        diff_r = nu_r - gamma * torch.where(r_term, nu_abs, nu_r_next)
        diff_abs = (1 - gamma) * nu_abs

        # weights of the mixture: (1 - rr) on expert samples, rr on replay samples, each with its
        # absorbing self-loops as if they were in the buffer
        abs_e = self.expert_absorbing * e_term.sum().to(diff_e.dtype)
        abs_r = self.replay_absorbing * r_term.sum().to(diff_r.dtype)
        mass_e, mass_r = n + abs_e, n + abs_r
        values = torch.cat([diff_e.reshape(-1), diff_r.reshape(-1), diff_abs.reshape(1), diff_abs.reshape(1)])
        log_w = torch.cat([
            torch.full((n,), math.log(1 - rr), device=values.device, dtype=values.dtype) - mass_e.log(),
            torch.full((n,), math.log(rr) if rr > 0 else -math.inf, device=values.device, dtype=values.dtype)
            - mass_r.log(),
            ((1 - rr) * abs_e / mass_e).log().reshape(1),
            (rr * abs_r / mass_r).log().reshape(1),
        ])
        non_linear = torch.logsumexp(values + log_w, dim=0)
        linear_e = (1 - gamma) * nu_init.mean()
        linear_r = (diff_r.sum() + abs_r * diff_abs) / mass_r
        objective = non_linear - ((1 - rr) * linear_e + rr * linear_r)

        out = {
            "loss_value_dice": objective,
            "loss_orthogonal": _gram_penalty(self._actor_layers, self.orthogonal_coef, "actor"),
            "nu_expert": nu_e.mean().detach(),
            "nu_replay": nu_r.mean().detach(),
            "nu_absorbing": nu_abs.detach(),
        }
        if self.gradient_penalty > 0:
            keep = ~(e_term | r_term).reshape(-1)
            pairs_e = (torch.cat([e_obs, e_next[keep]]), torch.cat([e_act, a_e_next[keep].detach()]))
            pairs_r = (torch.cat([r_obs, r_next[keep]]), torch.cat([r_act, a_r_next[keep].detach()]))
            penalty = interpolated_gradient_penalty(self.nu_network, pairs_e, pairs_r, eps=_EPS,
                                                    input_scale=getattr(self.nu_network, "scale", None))
            out["loss_gradient_penalty"] = self.gradient_penalty * penalty
            out["gradient_penalty"] = penalty.detach()
        return TensorDict(out, batch_size=[])
