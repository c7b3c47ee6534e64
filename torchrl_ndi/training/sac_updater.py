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

    A :class:`~torchrl_ndi.objectives.LockstepSACLoss` (``K`` seeds' parameters stacked, with
    its :class:`~torchrl_ndi.objectives.LockstepSoftUpdate`) is stepped the same way: its
    per-seed losses are summed before the backward pass, each seed's slice of a parameter gets
    that seed's own gradient, and Adam, element-wise, steps each slice as it would a run of its own.

    Args:
        loss: a :class:`~torchrl.objectives.SACLoss` (or a ``LockstepSACLoss``).
        target_updater: its :class:`~torchrl.objectives.SoftUpdate` (or ``LockstepSoftUpdate``).

    Keyword Args:
        actor_lr, critic_lr, alpha_lr: Adam learning rates (SAC: ``3e-4`` each). They also hold
            after :meth:`Checkpointer.restore <torchrl_ndi.training.Checkpointer.restore>`,
            which keeps the moments and step counts but not the saved rates.
        optimizer_layout: ``"separate"`` (default): three Adam optimisers (``actor_opt``,
            ``critic_opt``, ``alpha_opt``), as in TorchRL's SAC example; ``"joint"``: one Adam
            (``sac_opt``) with the three as parameter groups (same learning rates, same update
            rule, one ``step`` call: less Python per update). Checkpoints name the optimisers,
            so a run resumes only with the layout it was written with.
        adam_implementation: ``"fused"`` (default: one kernel per parameter group, the same
            update rule, fewer kernel launches; measured by ``benchmarks/adam_variants.py``,
            results in ``benchmarks/results/adam_variants.md``), ``"foreach"``, or ``"for-loop"`` (torch's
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
        optimizer_layout: str = "separate",
        adam_implementation: str = "fused",
    ) -> None:
        options = {"fused": {"fused": True}, "foreach": {"foreach": True}, "for-loop": {"foreach": False}}
        if adam_implementation not in options:
            raise ValueError(f"adam_implementation must be one of {sorted(options)}, got {adam_implementation!r}.")
        kw = options[adam_implementation]
        if optimizer_layout not in ("separate", "joint"):
            raise ValueError(f"optimizer_layout must be 'separate' or 'joint', got {optimizer_layout!r}.")
        groups = {
            "actor_opt": ([*loss.actor_network_params.flatten_keys().values()], actor_lr, "loss_actor"),
            "critic_opt": ([*loss.qvalue_network_params.flatten_keys().values()], critic_lr, "loss_qvalue"),
        }
        # a fixed temperature (``fixed_alpha=True``) is a buffer: nothing to step
        if loss.log_alpha.requires_grad:
            groups["alpha_opt"] = ([loss.log_alpha], alpha_lr, "loss_alpha")
        self.loss = loss
        self.target_updater = target_updater
        self._loss_keys = [key for _, _, key in groups.values()]
        if optimizer_layout == "joint":
            self._optimizers = {"sac_opt": torch.optim.Adam(
                [{"params": params, "lr": lr} for params, lr, _ in groups.values()], **kw)}
        else:
            self._optimizers = {name: torch.optim.Adam(params, lr=lr, **kw) for name, (params, lr, _) in groups.items()}

    @property
    def actor_opt(self) -> torch.optim.Optimizer | None:
        return self._optimizers.get("actor_opt")

    @property
    def critic_opt(self) -> torch.optim.Optimizer | None:
        return self._optimizers.get("critic_opt")

    @property
    def alpha_opt(self) -> torch.optim.Optimizer | None:
        return self._optimizers.get("alpha_opt")

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        """The optimisers by name, for checkpointing."""
        return dict(self._optimizers)

    def step(self, batch: TensorDictBase) -> dict[str, torch.Tensor]:
        """One update on ``batch``; returns the detached loss terms (tensors, no host sync; per seed for a lock-step loss).

        The three losses touch disjoint parameters (the actor loss reads detached Q-parameters
        and a detached temperature, the critic's target is computed without gradient, the
        temperature loss reads a detached log-probability), so one backward pass of their sum
        gives each optimiser exactly the gradient of its own loss.
        """
        out = self.loss(batch)
        for opt in self._optimizers.values():
            opt.zero_grad(set_to_none=True)
        sum(out[key].sum() for key in self._loss_keys).backward()
        for opt in self._optimizers.values():
            opt.step()
        self.target_updater.step()
        return {k: out[k].detach() for k in ("loss_actor", "loss_qvalue", "loss_alpha", "alpha", "entropy")}
