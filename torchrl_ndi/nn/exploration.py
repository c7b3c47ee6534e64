"""Exploration by Gaussian noise on the policy's mode (ValueDICE's behaviour policy)."""
from __future__ import annotations

from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torchrl.data import TensorSpec
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import AdditiveGaussianModule, ProbabilisticActor

__all__ = ["ModeActor", "make_gaussian_exploration_policy"]


class ModeActor(TensorDictModuleBase):
    """Runs a probabilistic actor with ``ExplorationType.DETERMINISTIC`` whatever the caller sets.

    A TorchRL collector sets ``ExplorationType.RANDOM`` so that exploration modules act; this
    wrapper keeps the wrapped actor on its mode meanwhile, so noise modules after it (such as
    :class:`~torchrl.modules.AdditiveGaussianModule`) are the only source of exploration.

    Args:
        actor: a TorchRL ``ProbabilisticActor``.
    """

    def __init__(self, actor: ProbabilisticActor) -> None:
        super().__init__()
        self.actor = actor
        self.in_keys = list(actor.in_keys)
        self.out_keys = list(actor.out_keys)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            return self.actor(tensordict)


def make_gaussian_exploration_policy(
    actor: ProbabilisticActor, action_spec: TensorSpec, *, sigma: float
) -> TensorDictSequential:
    """The behaviour policy ``clip(mode(pi(s)) + N(0, sigma^2))`` for a collector.

    ValueDICE's public code (Kostrikov et al., 2020) explores this way with ``sigma = 0.1``
    rather than by sampling its tanh-Gaussian. Built from TorchRL's
    :class:`~torchrl.modules.AdditiveGaussianModule` with a constant sigma, clipped to the
    action bounds (``safe=True``). Evaluation (``ExplorationType.DETERMINISTIC``) gives the mode.

    Args:
        actor: the tanh-Gaussian policy.
        action_spec: its bounded action spec.

    Keyword Args:
        sigma: the noise's standard deviation, in action units.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl.data import Bounded
        >>> from torchrl_ndi.agents import make_gaussian_exploration_policy, make_sac_actor
        >>> spec = Bounded(-1, 1, (2,))
        >>> actor = make_sac_actor(Bounded(-1, 1, (3,)), spec, hidden_sizes=(8,))
        >>> policy = make_gaussian_exploration_policy(actor, spec, sigma=0.1)
        >>> a = policy(TensorDict(observation=torch.randn(5, 3), batch_size=[5]))["action"]
        >>> bool((a.abs() <= 1).all())
        True
    """
    if sigma <= 0:
        raise ValueError(f"sigma must be > 0, got {sigma}.")
    noise = AdditiveGaussianModule(action_spec, sigma_init=sigma, sigma_end=sigma, annealing_num_steps=1,
                                   safe=True, device=action_spec.device)
    return TensorDictSequential(ModeActor(actor), noise)
