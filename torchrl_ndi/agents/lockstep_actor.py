"""The collection policy of K lock-step seeds: each seed's actor on its own copy of the env."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from tensordict.utils import NestedKey
from torchrl.data import TensorSpec
from torchrl.envs.utils import ExplorationType, exploration_type

from torchrl_ndi.objectives.lockstep_sac import LockstepSACLoss

__all__ = ["LockstepActor"]


class LockstepActor(TensorDictModuleBase):
    """Draws the actions of a :class:`~torchrl_ndi.objectives.LockstepSACLoss`'s ``K`` actors.

    It reads ``observation`` of shape ``[K, obs_dim]`` -- a batched env of ``K`` seeded copies,
    one per seed (TorchRL's :class:`~torchrl.envs.SerialEnv`), as a collector steps it -- and
    writes ``action`` of shape ``[K, act_dim]``: row ``k`` is drawn from seed ``k``'s current
    tanh-Gaussian policy with seed ``k``'s generator (the loss's ``generators``), the stacked
    actors running as one batched matmul per layer. With ``uniform`` set (SAC's random warm-up),
    row ``k`` is uniform in the action bounds, also drawn from seed ``k``'s generator, so no
    seed's data depends on the others.

    It collects only (``ExplorationType.RANDOM``, or unset): evaluate a seed with
    its own actor (:meth:`~torchrl_ndi.objectives.LockstepSACLoss.copy_seed_to`), as a single
    run is evaluated.

    Part of the lock-step multi-seed runs of NDI (Kim et al., "Imitation with Neural Density
    Models", NeurIPS 2021) and of its SAC-based baselines.

    Args:
        loss: the lock-step loss whose actors collect.
        action_spec: the bounded action spec of one copy of the env (for the uniform warm-up).

    Keyword Args:
        observation_key: what the actors read. Default ``"observation"``.
        action_key: where the action goes. Default ``"action"``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Bounded
        >>> from torchrl.envs.utils import ExplorationType, set_exploration_type
        >>> from torchrl_ndi.agents import LockstepActor, make_sac_actor, make_sac_loss, make_sac_qvalue
        >>> from torchrl_ndi.objectives import LockstepSACLoss
        >>> o, a = Bounded(-1, 1, (3,)), Bounded(-2, 2, (2,))
        >>> loss = LockstepSACLoss([make_sac_loss(make_sac_actor(o, a, hidden_sizes=(8,)),
        ...                                       make_sac_qvalue(o, a, hidden_sizes=(8,)), action_spec=a)[0]
        ...                         for _ in range(3)])
        >>> policy = LockstepActor(loss, a)
        >>> with set_exploration_type(ExplorationType.RANDOM):
        ...     action = policy(TensorDict(observation=torch.randn(3, 3), batch_size=[3]))["action"]
        >>> action.shape, bool((action.abs() <= 2).all())
        (torch.Size([3, 2]), True)
    """

    def __init__(self, loss: LockstepSACLoss, action_spec: TensorSpec, *, observation_key: NestedKey = "observation",
                 action_key: NestedKey = "action") -> None:
        super().__init__()
        self.loss = loss
        self.in_keys = [observation_key]
        self.out_keys = [action_key]
        space = getattr(action_spec, "space", None)
        if space is None or not hasattr(space, "low"):
            raise ValueError(f"LockstepActor needs a bounded action spec, got {type(action_spec).__name__}.")
        device = loss.log_alpha.device
        self.register_buffer("_low", torch.as_tensor(space.low, dtype=torch.float32, device=device), persistent=False)
        self.register_buffer("_high", torch.as_tensor(space.high, dtype=torch.float32, device=device), persistent=False)
        self.uniform = False

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        if exploration_type() not in (None, ExplorationType.RANDOM):  # None: unset, a sampling actor's default
            raise RuntimeError(f"LockstepActor only collects (ExplorationType.RANDOM), got {exploration_type()}: "
                               "evaluate each seed with its own actor, LockstepSACLoss.copy_seed_to(k, loss_k).actor_network.")
        obs = tensordict.get(self.in_keys[0])
        k = self.loss.num_seeds
        if obs.shape[0] != k or obs.ndim != 2:
            raise ValueError(f"LockstepActor reads [K={k}, obs_dim] observations (one env copy per seed), got "
                             f"{tuple(obs.shape)}.")
        with torch.no_grad():
            if self.uniform:
                u = torch.empty(k, self._low.numel(), device=obs.device)
                for seed, gen in enumerate(self.loss.generators):
                    u[seed].uniform_(generator=gen)
                action = self._low + (self._high - self._low) * u
            else:
                loc, scale = self.loss.actor_loc_scale(obs.unsqueeze(1))
                noise = torch.empty_like(loc)
                for seed, gen in enumerate(self.loss.generators):
                    noise[seed].normal_(generator=gen)
                action = self.loss.sample(loc, scale, noise)[0].squeeze(1)
        tensordict.set(self.out_keys[0], action)
        return tensordict
