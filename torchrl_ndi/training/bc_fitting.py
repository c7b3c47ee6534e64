"""Behavioural cloning of a policy on expert pairs, and BC pre-training of any method's actor."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.modules import ProbabilisticActor
from torchrl.objectives import BCLoss

from torchrl_ndi.data.demonstrations import validate_transitions
from torchrl_ndi.training.supervised import FitResult, fit_loss_module, split_data

__all__ = ["fit_bc"]


def fit_bc(
    actor: ProbabilisticActor,
    demonstrations: TensorDictBase,
    *,
    loss_function: str | None = None,
    epochs: int = 200,
    batch_size: int = 256,
    lr: float = 1e-3,
    validation_fraction: float = 0.1,
    patience: int | None = 20,
    min_updates: int = 0,
    seed: int = 0,
    progress: bool = True,
) -> FitResult:
    """Fits ``actor`` to the expert's ``(observation, action)`` pairs with TorchRL's ``BCLoss``.

    The baseline of Kim et al. (NeurIPS 2021, appendix B): a 2 x 256 MLP policy,
    observations standardised (give the actor a
    :class:`~torchrl_ndi.agents.Standardizer` built from the demonstrations), early
    stopping when the validation loss stops improving (``patience`` epochs). The same
    function pre-trains any method's actor (the paper's Table 8, ``epochs`` = 100-200).

    TorchRL's :class:`~torchrl.objectives.BCLoss` fits as it is: with a tanh-Gaussian
    actor its default is the negative log-likelihood of the expert action (its
    ``safe_tanh`` keeps saturated expert actions at the bounds finite), and
    ``loss_function="mse"`` regresses the deterministic (mean) action instead.

    Args:
        actor: the policy to train in place.
        demonstrations: flat TensorDict of expert transitions.

    Keyword Args:
        loss_function: ``None`` for the NLL (default) or one of BCLoss's (``"mse"``, ``"l1"``, ...).
        epochs: at most this many epochs.
        batch_size: pairs per step.
        lr: Adam learning rate.
        validation_fraction: share held out for early stopping.
        patience: epochs without validation improvement before stopping; ``None`` runs all.
            With one short demonstration the held-out share is a handful of pairs (5 of
            PointReach's 50), whose loss can stay flat for dozens of epochs while the fit
            improves; early stopping then keeps an untrained policy (logged as a warning).
            Run all epochs (``None``) there, or set ``min_updates``.
        min_updates: at least this many gradient steps, whatever ``epochs`` and ``patience``
            say (``epochs`` is raised to reach them; early stopping waits for them). An epoch of
            a small data set is a single step, so an epoch-counted patience shrinks with the data.
            Default ``0``, the epochs alone.
        seed: seeds the split and the batch order.
        progress: show a progress bar.

    Examples:
        >>> import torch
        >>> from torchrl.envs import GymEnv
        >>> from torchrl_ndi.agents import make_sac_actor
        >>> from torchrl_ndi.training import fit_bc
        >>> env = GymEnv("Pendulum-v1")
        >>> actor = make_sac_actor(env.observation_spec["observation"], env.action_spec, hidden_sizes=(16,))
        >>> demos = env.rollout(64).reshape(-1)
        >>> fit_bc(actor, demos, epochs=3, progress=False).best_epoch >= 0
        True
    """
    validate_transitions(demonstrations)
    loss = BCLoss(actor, loss_function=loss_function)
    keys = [*actor.in_keys, "action"]
    data = demonstrations.select(*keys)
    device = next(actor.parameters()).device
    data = data.to(device)
    train, val = split_data(data, validation_fraction, torch.Generator().manual_seed(int(seed)))
    return fit_loss_module(
        loss, train, val, parameters=actor.parameters(), state_module=actor, epochs=epochs,
        batch_size=batch_size, lr=lr, seed=seed, patience=patience,
        min_updates=min_updates, progress=progress, desc="fit BC",
    )
