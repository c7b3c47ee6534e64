"""K independent SAC learners, one per seed, computed as one pass over parameters stacked by seed."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase, TensorDictParams
from tensordict.utils import NestedKey
from torch import nn
from torchrl.objectives import LossModule
from torchrl.objectives.value import TD0Estimator

from torchrl_ndi.nn.tanh_normal import tanh_normal_rsample
from torchrl_ndi.objectives.fused_sac import batched_linear, clamped_temperature, FusedSACLoss, q_network_input

__all__ = ["LockstepSACLoss"]

_FALLBACK = "one FusedSACLoss per run (single-run mode)"


def _check_generators(generators: Sequence[torch.Generator], seeds: int) -> list[torch.Generator]:
    generators = list(generators)
    if len(generators) != seeds:
        raise ValueError(f"One torch.Generator per seed is needed: got {len(generators)} for {seeds} seeds.")
    return generators


def _same(a: object, b: object) -> bool:
    """Equality of two settings, tensors compared element-wise."""
    return torch.equal(a, b) if isinstance(a, torch.Tensor) else a == b


class LockstepSACLoss(LossModule):
    """``K`` SAC learners of one configuration, their parameters stacked along a leading seed dimension.

    Each seed keeps its own actor, twin Q-networks, target Q-networks and temperature; what is
    shared is the computation: every layer of the ``K`` actors runs as one batched matmul
    (``baddbmm`` over seeds), every layer of the ``K x 2`` Q-networks as another, so ``K``
    small updates become one larger one. The losses of seed ``k`` are those of
    :class:`~torchrl_ndi.objectives.FusedSACLoss` (TorchRL's SAC v2, TD(0) target) on seed
    ``k``'s batch, with its own random draws: each seed has a :class:`torch.Generator`, drawn in
    the order ``FusedSACLoss`` draws from torch's global one, so a seed's numbers do not depend
    on which other seeds share the process (``tests/test_lockstep.py`` checks both).

    The losses come back per seed (shape ``[K]``). Their *sum* over seeds is what to
    differentiate: seed ``k``'s parameters enter only seed ``k``'s losses, so the summed
    gradient of each slice is that seed's own gradient, and an element-wise optimiser (Adam)
    steps each slice as it would step a run of its own
    (:class:`~torchrl_ndi.training.LockstepSACUpdater`).

    Built for the multi-seed experiments of NDI (Kim et al., "Imitation with Neural Density
    Models", NeurIPS 2021) and its SAC-based baselines: stacking seeds is how one process keeps
    a CPU's cores, or a GPU, busy with updates that are each too small to.

    Args:
        losses: one :class:`~torchrl_ndi.objectives.FusedSACLoss` per seed, all of the same
            networks, temperature settings, ``gamma`` and ``matmul_dtype`` (built, for example, by
            :meth:`~torchrl_ndi.training.SACAgent.from_config` after seeding torch with each
            seed). Their current parameters, targets and temperatures are copied in; the losses
            themselves are not changed (:meth:`copy_seed_to` writes a seed's state back to one).

    Keyword Args:
        generators: one :class:`torch.Generator` per seed, on the parameters' device, for the
            actor's noise. ``None``: generators seeded ``0 .. K-1``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Bounded
        >>> from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
        >>> from torchrl_ndi.objectives import LockstepSACLoss
        >>> o, a = Bounded(-1, 1, (3,)), Bounded(-1, 1, (2,))
        >>> losses = []
        >>> for seed in (0, 1, 2):
        ...     _ = torch.manual_seed(seed)
        ...     losses.append(make_sac_loss(make_sac_actor(o, a, hidden_sizes=(8,)),
        ...                                 make_sac_qvalue(o, a, hidden_sizes=(8,)), action_spec=a)[0])
        >>> loss = LockstepSACLoss(losses)
        >>> batch = TensorDict(observation=torch.randn(3, 4, 3), action=torch.rand(3, 4, 2) * 2 - 1,
        ...                    next=TensorDict(observation=torch.randn(3, 4, 3), reward=torch.randn(3, 4, 1),
        ...                                    terminated=torch.zeros(3, 4, 1, dtype=torch.bool),
        ...                                    done=torch.zeros(3, 4, 1, dtype=torch.bool)), batch_size=[3, 4])
        >>> out = loss(batch)
        >>> out["loss_qvalue"].shape, loss.num_seeds
        (torch.Size([3]), 3)
    """

    @dataclass
    class _AcceptedKeys:
        """The batch entries the loss reads; change them with :meth:`set_keys`.

        Attributes:
            action: the action taken. Default ``"action"``.
            reward: the reward, under ``"next"``. Default ``"reward"``.
            terminated: the termination flag, under ``"next"``. Default ``"terminated"``.
        """

        action: NestedKey = "action"
        reward: NestedKey = "reward"
        terminated: NestedKey = "terminated"

    default_keys = _AcceptedKeys
    tensor_keys: _AcceptedKeys

    def __init__(self, losses: Sequence[FusedSACLoss], *, generators: Sequence[torch.Generator] | None = None) -> None:
        super().__init__()
        losses = list(losses)
        if not losses:
            raise ValueError("LockstepSACLoss needs at least one FusedSACLoss (one per seed).")
        bad = [type(loss).__name__ for loss in losses if not isinstance(loss, FusedSACLoss)]
        if bad:
            raise ValueError(f"LockstepSACLoss stacks FusedSACLoss modules, got {bad}; build the losses with "
                             "make_sac_loss(..., implementation='fused').")
        template = losses[0]
        self._check_alike(losses)
        self.num_seeds = len(losses)
        self.num_qvalue_nets = template.num_qvalue_nets
        self.gamma = float(template.value_estimator.gamma)
        self.target_entropy = None if template.target_entropy is None else float(template.target_entropy)
        self.min_log_alpha, self.max_log_alpha = template.min_log_alpha, template.max_log_alpha
        self.matmul_dtype = template.matmul_dtype
        self._actor_layers, self._q_layers = template._actor_layers, template._q_layers
        self._actor_output_key, self._q_output_key = template._actor_output_key, template._q_output_key
        self._actor_in_key, self._q_in_keys = template._actor_in_key, template._q_in_keys
        self._affine = (template._action_mid, template._action_half) if template._has_affine else None
        self._template_action_key = template.tensor_keys.action

        def stack(name: str) -> TensorDict:
            return torch.stack([getattr(loss, name).data.clone() for loss in losses])

        self.actor_network_params = TensorDictParams(stack("actor_network_params"))
        self.qvalue_network_params = TensorDictParams(stack("qvalue_network_params"))
        self.qvalue_target_params = TensorDictParams(stack("target_qvalue_network_params"), no_convert=True)
        self.log_alpha = nn.Parameter(torch.stack([loss.log_alpha.detach().clone() for loss in losses]),
                                      requires_grad=template.log_alpha.requires_grad)
        device = self.log_alpha.device
        self.generators = (_check_generators(generators, self.num_seeds) if generators is not None
                           else [torch.Generator(device).manual_seed(k) for k in range(self.num_seeds)])

    @staticmethod
    def _check_alike(losses: list[FusedSACLoss]) -> None:
        first = losses[0]
        for k, loss in enumerate(losses[1:], 1):
            for what, a, b in (("matmul_dtype", first.matmul_dtype, loss.matmul_dtype),
                               ("gamma", first.value_estimator.gamma, loss.value_estimator.gamma),
                               ("target_entropy", first.target_entropy, loss.target_entropy),
                               ("num_qvalue_nets", first.num_qvalue_nets, loss.num_qvalue_nets),
                               ("learned temperature", first.log_alpha.requires_grad, loss.log_alpha.requires_grad)):
                if not _same(a, b):
                    raise ValueError(f"Seed {k}'s loss has {what} {b!r}, seed 0's {a!r}: lock-step seeds run "
                                     f"one configuration. Build every loss from the same config, or use {_FALLBACK}.")
            if not isinstance(loss.value_estimator, TD0Estimator):
                raise ValueError(f"LockstepSACLoss implements the TD(0) target; seed {k}'s loss has "
                                 f"{type(loss.value_estimator).__name__}.")
            for name in ("actor_network_params", "qvalue_network_params"):
                a, b = getattr(first, name), getattr(loss, name)
                if set(a.keys(True, True)) != set(b.keys(True, True)) or any(
                        a.get(key).shape != b.get(key).shape for key in a.keys(True, True)):
                    raise ValueError(f"Seed {k}'s {name} differ in structure from seed 0's; lock-step seeds "
                                     "need the same networks.")
        for layers, owner in ((first._actor_layers, "actor"), (first._q_layers, "Q-network")):
            for key, module in layers:
                if key is None and any(True for _ in module.buffers()):
                    raise ValueError(f"The {owner}'s {type(module).__name__} holds buffers, which lock-step "
                                     f"would share between seeds; use {_FALLBACK}.")

    # ---- the stacked networks as tensor code -------------------------------------------------
    def actor_loc_scale(self, obs: torch.Tensor, params: TensorDictBase | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """The ``K`` actors' ``(loc, scale)`` on ``obs`` of shape ``[K, N, obs_dim]``."""
        params = self.actor_network_params if params is None else params
        h = obs
        for key, layer in self._actor_layers[:-1]:
            if key is None:
                h = layer(h)
            else:
                dt = torch.float32 if key == self._actor_output_key else self.matmul_dtype
                h = batched_linear(h, params.get(key), params.get((*key[:-1], "bias"), None), dt)
        return self._actor_layers[-1][1](h.float())

    def qvalues(self, inputs: torch.Tensor, params: TensorDictBase) -> torch.Tensor:
        """``[K, num_qvalue_nets, N]`` Q-values of ``inputs`` (``[K, N, in]``) under stacked ``params``."""
        k, n = inputs.shape[:2]
        q = self.num_qvalue_nets
        h = inputs.unsqueeze(1).expand(k, q, *inputs.shape[1:]).reshape(k * q, n, inputs.shape[-1])
        for key, layer in self._q_layers:
            if key is None:
                h = layer(h)
                continue
            dt = torch.float32 if key == self._q_output_key else self.matmul_dtype
            weight = params.get(key)
            bias = params.get((*key[:-1], "bias"), None)
            h = batched_linear(h, weight.reshape(k * q, *weight.shape[2:]),
                             None if bias is None else bias.reshape(k * q, *bias.shape[2:]), dt)
        return h.float().reshape(k, q, n)

    def sample(self, loc: torch.Tensor, scale: torch.Tensor, noise: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Tanh-Gaussian actions and log-probabilities for ``noise`` (any leading shape)."""
        return tanh_normal_rsample(loc, scale, noise, self._affine)

    def _q_input(self, tensordict: TensorDictBase, action: torch.Tensor) -> torch.Tensor:
        return q_network_input(tensordict, action, self._q_in_keys, self._template_action_key)

    def current_alpha(self) -> torch.Tensor:
        """The ``K`` temperatures, ``log_alpha`` first clamped as :class:`~torchrl.objectives.SACLoss` does."""
        return clamped_temperature(self.log_alpha, self.min_log_alpha, self.max_log_alpha)

    # ---- the loss ------------------------------------------------------------------------------
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Per-seed SAC losses of a ``[K, B]`` batch (seed ``k``'s transitions in row ``k``).

        Returns:
            a TensorDict of ``loss_actor``, ``loss_qvalue``, ``loss_alpha``, ``alpha`` and
            ``entropy``, each of shape ``[K]``.
        """
        FusedSACLoss._refuse_loss_masks(tensordict)  # as the single-run loss: a mask would be silently ignored
        keys = self.tensor_keys
        obs = tensordict.get(self._actor_in_key)
        if obs.ndim != 3 or obs.shape[0] != self.num_seeds:
            raise ValueError(f"LockstepSACLoss takes a [K={self.num_seeds}, B] batch (seed k's transitions in row "
                             f"k), got observations of shape {tuple(obs.shape)}.")
        next_td = tensordict.get("next")
        next_obs = next_td.get(self._actor_in_key)
        k, b = obs.shape[:2]
        with torch.no_grad():  # as FusedSACLoss: no backward through the next states' actor pass
            next_loc, next_scale = self.actor_loc_scale(next_obs)
        loc, scale = self.actor_loc_scale(obs)
        # per seed, FusedSACLoss's order of draws: the next actions' noise first, then the current ones
        noise_next, noise = torch.empty_like(next_loc), torch.empty_like(loc)
        for seed, gen in enumerate(self.generators):
            noise_next[seed].normal_(generator=gen)
            noise[seed].normal_(generator=gen)
        action_pi, log_prob = self.sample(loc, scale, noise)
        alpha = self.current_alpha()
        with torch.no_grad():
            next_action, next_log_prob = self.sample(next_loc, next_scale, noise_next)
            next_q = self.qvalues(self._q_input(next_td, next_action), self.qvalue_target_params)
            next_value = (next_q - alpha.view(k, 1, 1) * next_log_prob.unsqueeze(1)).min(1)[0]
            reward = next_td.get(keys.reward).reshape(k, b)
            not_terminated = (~next_td.get(keys.terminated).reshape(k, b)).to(reward.dtype)
            target = reward + self.gamma * not_terminated * next_value
        td_error = self.qvalues(self._q_input(tensordict, tensordict.get(keys.action)),
                                self.qvalue_network_params) - target.unsqueeze(1)
        min_q_pi = self.qvalues(self._q_input(tensordict, action_pi), self.qvalue_network_params.detach()).min(1)[0]
        loss_actor = (alpha.view(k, 1) * log_prob - min_q_pi).mean(1)
        loss_qvalue = td_error.pow(2).sum(1).mean(1)
        if self.target_entropy is None:
            loss_alpha = torch.zeros_like(loss_actor)
        else:
            loss_alpha = (-self.log_alpha.view(k, 1) * (log_prob.detach() + self.target_entropy)).mean(1)
        return TensorDict({"loss_actor": loss_actor, "loss_qvalue": loss_qvalue, "loss_alpha": loss_alpha,
                           "alpha": alpha, "entropy": -log_prob.detach().mean(1)}, batch_size=[])

    # ---- one seed at a time ----------------------------------------------------------------------
    @torch.no_grad()
    def copy_seed_to(self, seed_index: int, loss: FusedSACLoss) -> FusedSACLoss:
        """Writes seed ``seed_index``'s parameters, targets and temperature into ``loss`` (one run's loss).

        Its actor then *is* that seed's policy, for evaluation or for a checkpoint that a
        single run can resume from.
        """
        if not 0 <= seed_index < self.num_seeds:
            raise IndexError(f"seed_index {seed_index} is outside 0..{self.num_seeds - 1}.")
        loss.actor_network_params.data.copy_(self.actor_network_params[seed_index].data)
        loss.qvalue_network_params.data.copy_(self.qvalue_network_params[seed_index].data)
        loss.target_qvalue_network_params.data.copy_(self.qvalue_target_params[seed_index].data)
        loss.log_alpha.data.copy_(self.log_alpha[seed_index].data)
        return loss

    @torch.no_grad()
    def copy_seed_from(self, seed_index: int, loss: FusedSACLoss) -> None:
        """The converse of :meth:`copy_seed_to`: seed ``seed_index`` takes ``loss``'s state."""
        if not 0 <= seed_index < self.num_seeds:
            raise IndexError(f"seed_index {seed_index} is outside 0..{self.num_seeds - 1}.")
        self.actor_network_params.data[seed_index].copy_(loss.actor_network_params.data)
        self.qvalue_network_params.data[seed_index].copy_(loss.qvalue_network_params.data)
        self.qvalue_target_params.data[seed_index].copy_(loss.target_qvalue_network_params.data)
        self.log_alpha.data[seed_index].copy_(loss.log_alpha.data)


class LockstepSoftUpdate:
    """Polyak averaging of a :class:`LockstepSACLoss`'s target Q-networks, all seeds in one call.

    The rule of TorchRL's :class:`~torchrl.objectives.SoftUpdate` (``target.lerp_(source, 1 - eps)``
    with ``eps = 1 - tau``), applied to the stacked parameters: element-wise, so each seed's
    targets move exactly as a run of its own would move them.

    Args:
        loss: the lock-step loss.

    Keyword Args:
        tau: the averaging rate (SAC: ``0.005``).

    Examples:
        >>> import torch
        >>> from torchrl.data import Bounded
        >>> from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
        >>> from torchrl_ndi.objectives import LockstepSACLoss, LockstepSoftUpdate
        >>> o, a = Bounded(-1, 1, (3,)), Bounded(-1, 1, (2,))
        >>> loss = LockstepSACLoss([make_sac_loss(make_sac_actor(o, a, hidden_sizes=(8,)),
        ...                                       make_sac_qvalue(o, a, hidden_sizes=(8,)), action_spec=a)[0]
        ...                         for _ in range(2)])
        >>> with torch.no_grad():
        ...     _ = loss.qvalue_network_params.data.apply_(lambda p: p.add_(1.0))
        >>> before = loss.qvalue_target_params.clone()
        >>> LockstepSoftUpdate(loss, tau=0.5).step()
        >>> moved = loss.qvalue_target_params.data - before.data
        >>> all(torch.allclose(d, torch.full_like(d, 0.5)) for d in moved.values(True, True))
        True
    """

    def __init__(self, loss: LockstepSACLoss, *, tau: float) -> None:
        if not 0.0 < tau <= 1.0:
            raise ValueError(f"tau must be in (0, 1], got {tau}.")
        self.loss = loss
        self._weight = 1 - (1 - float(tau))  # SoftUpdate's own arithmetic, so the targets match to the bit

    @torch.no_grad()
    def step(self) -> None:
        self.loss.qvalue_target_params.data.lerp_(self.loss.qvalue_network_params.data, self._weight)
