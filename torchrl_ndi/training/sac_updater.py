"""One SAC gradient step (actor, critics, temperature, target networks) on a replay batch."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.objectives import SACLoss, SoftUpdate

__all__ = ["SACUpdater"]


class SACUpdater:
    """Owns SAC's three Adam optimisers and applies one update per call.

    The update is TorchRL's: ``SACLoss`` (or ``DiscreteSACLoss``) gives ``loss_actor``, ``loss_qvalue`` and
    ``loss_alpha``; each is stepped by its own optimiser (as in TorchRL's SAC example
    and the original SAC), then the target Q-networks are moved by Polyak averaging. A fixed
    temperature (``fixed_alpha=True``) has no optimiser.

    Args:
        loss: a :class:`~torchrl.objectives.SACLoss`.
        target_updater: its :class:`~torchrl.objectives.SoftUpdate`.

    Keyword Args:
        actor_lr, critic_lr, alpha_lr: Adam learning rates (SAC: ``3e-4`` each).
        adam_implementation: ``"fused"`` (default: one kernel per parameter group, the same
            update rule; 1.11x the SAC updates per second of the for-loop one, median of 6, on a
            2-core CPU: see
            ``benchmarks/results/adam_variants.md``), ``"foreach"``, or ``"for-loop"`` (torch's
            per-tensor reference implementation, torch's CPU default).

    Examples:
        >>> from torchrl.envs import GymEnv
        >>> from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
        >>> from torchrl_ndi.training import SACUpdater
        >>> env = GymEnv("Pendulum-v1")
        >>> o, a = env.observation_spec["observation"], env.action_spec
        >>> loss, target = make_sac_loss(make_sac_actor(o, a, hidden_sizes=(8,)),
        ...                              make_sac_qvalue(o, a, hidden_sizes=(8,)), action_spec=a)
        >>> updater = SACUpdater(loss, target)
        >>> sorted(updater.step(env.rollout(4).reshape(-1)).keys())
        ['alpha', 'entropy', 'loss_actor', 'loss_alpha', 'loss_qvalue']
    """

    def __init__(
        self,
        loss: SACLoss,
        target_updater: SoftUpdate,
        *,
        actor_lr: float = 3e-4,
        critic_lr: float = 3e-4,
        alpha_lr: float = 3e-4,
        adam_implementation: str = "fused",
    ) -> None:
        options = {"fused": {"fused": True}, "foreach": {"foreach": True}, "for-loop": {"foreach": False}}
        if adam_implementation not in options:
            raise ValueError(f"adam_implementation must be one of {sorted(options)}, got {adam_implementation!r}.")
        kw = options[adam_implementation]
        self.loss = loss
        self.target_updater = target_updater
        self.actor_opt = torch.optim.Adam(loss.actor_network_params.flatten_keys().values(), lr=actor_lr, **kw)
        self.critic_opt = torch.optim.Adam(loss.qvalue_network_params.flatten_keys().values(), lr=critic_lr, **kw)
        # a fixed temperature (``fixed_alpha=True``) is a buffer: nothing to step
        self.alpha_opt = torch.optim.Adam([loss.log_alpha], lr=alpha_lr, **kw) if loss.log_alpha.requires_grad else None

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        """The optimisers by name, for checkpointing."""
        opts = {"actor_opt": self.actor_opt, "critic_opt": self.critic_opt, "alpha_opt": self.alpha_opt}
        return {name: opt for name, opt in opts.items() if opt is not None}

    def step(self, batch: TensorDictBase) -> dict[str, torch.Tensor]:
        """One update on ``batch``; returns the detached loss terms (tensors, no host sync)."""
        out = self.loss(batch)
        for opt, key in ((self.actor_opt, "loss_actor"), (self.critic_opt, "loss_qvalue"), (self.alpha_opt, "loss_alpha")):
            if opt is None:
                continue
            opt.zero_grad(set_to_none=True)
            out[key].backward()
            opt.step()
        self.target_updater.step()
        return {k: out[k].detach() for k in ("loss_actor", "loss_qvalue", "loss_alpha", "alpha", "entropy")}
