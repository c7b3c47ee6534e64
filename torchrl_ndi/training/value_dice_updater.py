"""One ValueDICE update (both players of the min-max game) on a replay batch and an expert batch."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from torchrl_ndi.objectives.value_dice import ValueDICELoss

__all__ = ["ValueDICEUpdater"]


class ValueDICEUpdater:
    """Owns ValueDICE's two Adam optimisers (``nu`` and the actor) and applies one update per call.

    :class:`~torchrl_ndi.objectives.ValueDICELoss` routes the actor's gradient through a gradient
    reversal, so one backward pass of the sum of its ``loss_*`` terms gives ``nu`` the gradient
    of ``J + GP`` and the actor that of ``-J + ortho`` (Kostrikov et al., ICLR 2020; the
    baseline of Kim et al., NeurIPS 2021). Each optimiser then steps its own parameters, as
    the public code's two tapes do.

    Args:
        loss: the :class:`~torchrl_ndi.objectives.ValueDICELoss`.

    Keyword Args:
        nu_lr: Adam learning rate of ``nu`` and ``nu_absorbing`` (public code: ``1e-3``).
        actor_lr: Adam learning rate of the actor (public code: ``1e-5``).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Bounded
        >>> from torchrl_ndi.agents import StateActionMLP, make_sac_actor
        >>> from torchrl_ndi.objectives import ValueDICELoss
        >>> from torchrl_ndi.training import ValueDICEUpdater
        >>> actor = make_sac_actor(Bounded(-1, 1, (3,)), Bounded(-1, 1, (2,)), hidden_sizes=(8,))
        >>> updater = ValueDICEUpdater(ValueDICELoss(StateActionMLP(3, 2, hidden_sizes=(8,)), actor))
        >>> def batch(n):
        ...     nxt = TensorDict(observation=torch.randn(n, 3), terminated=torch.zeros(n, 1, dtype=torch.bool))
        ...     return TensorDict(observation=torch.randn(n, 3), action=torch.rand(n, 2) * 2 - 1, next=nxt,
        ...                       batch_size=[n])
        >>> td = batch(16); td["expert"] = batch(16)
        >>> sorted(k for k in updater.step(td) if k.startswith("loss_"))
        ['loss_gradient_penalty', 'loss_orthogonal', 'loss_value_dice']
    """

    def __init__(self, loss: ValueDICELoss, *, nu_lr: float = 1e-3, actor_lr: float = 1e-5) -> None:
        if not isinstance(loss, ValueDICELoss):
            raise TypeError(f"ValueDICEUpdater takes a ValueDICELoss, got {type(loss).__name__}.")
        for name, lr in (("nu_lr", nu_lr), ("actor_lr", actor_lr)):
            if not lr > 0:
                raise ValueError(f"{name} must be > 0, got {lr}.")
        self.loss = loss
        self.nu_opt = torch.optim.Adam(loss.nu_parameters(), lr=nu_lr)
        self.actor_opt = torch.optim.Adam(loss.actor_network.parameters(), lr=actor_lr)

    def optimizers(self) -> dict[str, torch.optim.Optimizer]:
        """The optimisers by name (``nu_opt``, ``actor_opt``), for checkpointing."""
        return {"nu_opt": self.nu_opt, "actor_opt": self.actor_opt}

    def step(self, batch: TensorDictBase) -> dict[str, torch.Tensor]:
        """One update on ``batch`` (replay at the root, expert under ``"expert"``); returns the loss's detached outputs."""
        out = self.loss(batch)
        self.nu_opt.zero_grad(set_to_none=True)
        self.actor_opt.zero_grad(set_to_none=True)
        sum(v for k, v in out.items() if k.startswith("loss_")).backward()
        self.nu_opt.step()
        self.actor_opt.step()
        return {k: v.detach() for k, v in out.items()}
