"""Phase 1 of NDI: fitting a density model to expert state-action pairs."""
from __future__ import annotations

import copy
import logging
import math
from dataclasses import dataclass, field

import torch
from tensordict import TensorDictBase
from torchrl.objectives import LossModule
from tqdm.auto import tqdm

from torchrl_ndi.data.demonstrations import validate_transitions
from torchrl_ndi.density.base import DensityModel

__all__ = ["fit_density", "DensityFitResult"]

logger = logging.getLogger(__name__)


@dataclass
class DensityFitResult:
    """What :func:`fit_density` measured.

    Attributes:
        train_loss: mean training loss per epoch.
        validation_loss: validation loss per epoch (empty without a validation split).
        best_epoch: the epoch whose weights were kept (lowest validation loss, or the last).
    """

    train_loss: list[float] = field(default_factory=list)
    validation_loss: list[float] = field(default_factory=list)
    best_epoch: int = -1


def _loss_value(loss_module: LossModule, batch: TensorDictBase) -> torch.Tensor:
    out = loss_module(batch)
    return sum(v for k, v in out.items() if k.startswith("loss_"))


def fit_density(
    loss_module: LossModule,
    demonstrations: TensorDictBase,
    *,
    epochs: int = 200,
    batch_size: int = 256,
    lr: float = 1e-4,
    validation_fraction: float = 0.1,
    seed: int = 0,
    standardize: bool = True,
    progress: bool = True,
) -> DensityFitResult:
    """Fits ``loss_module.density`` to the ``(observation, action)`` pairs of ``demonstrations``.

    Defaults are the paper's (Kim et al., NeurIPS 2021, appendix B): Adam, learning
    rate ``1e-4``, batch 256, 200 epochs. A random ``validation_fraction`` of the pairs is
    held out; the weights of the epoch with the lowest validation loss are kept (the
    last epoch's without a validation split). Standardisation statistics are taken from
    the training split and stored in the model.

    Args:
        loss_module: a density loss (:class:`~torchrl_ndi.objectives.DensityNLLLoss`,
            :class:`~torchrl_ndi.objectives.SlicedScoreMatchingLoss`) holding ``.density``.
        demonstrations: flat TensorDict of expert transitions.

    Keyword Args:
        epochs: passes over the training split.
        batch_size: pairs per gradient step.
        lr: Adam learning rate.
        validation_fraction: share of pairs held out, in ``[0, 1)``; ``0`` disables it.
        seed: seeds the split, the batch order and the model's random draws.
        standardize: set the model's standardisation from the training split.
        progress: show a progress bar.

    Returns:
        A :class:`DensityFitResult` with the loss curves.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.density import MADE
        >>> from torchrl_ndi.objectives import DensityNLLLoss
        >>> from torchrl_ndi.training import fit_density
        >>> demos = TensorDict(observation=torch.randn(64, 2), action=torch.randn(64, 1), batch_size=[64])
        >>> result = fit_density(DensityNLLLoss(MADE(2, 1, hidden_sizes=(8, 8))), demos, epochs=2, progress=False)
        >>> len(result.train_loss)
        2
    """
    density: DensityModel = getattr(loss_module, "density", None)
    if not isinstance(density, DensityModel):
        raise TypeError("loss_module must hold the model to fit as `.density` (a DensityModel).")
    keys = loss_module.tensor_keys
    validate_transitions(
        demonstrations,
        observation_key=keys.observation,
        action_key=keys.action,
        observation_dim=density.observation_dim,
        action_dim=density.action_dim,
    )
    if not 0.0 <= validation_fraction < 1.0:
        raise ValueError(f"validation_fraction must be in [0, 1), got {validation_fraction}.")
    if epochs < 1 or batch_size < 1:
        raise ValueError(f"epochs and batch_size must be >= 1, got {epochs} and {batch_size}.")
    device = density.loc.device
    data = demonstrations.select(keys.observation, keys.action).to(device)
    n = data.shape[0]
    generator = torch.Generator().manual_seed(int(seed))
    perm = torch.randperm(n, generator=generator)
    n_val = int(math.floor(n * validation_fraction))
    if validation_fraction > 0 and n - n_val < 2:
        raise ValueError(f"Only {n} pairs: too few to hold out {validation_fraction:.0%} for validation.")
    val, train = data[perm[:n_val]], data[perm[n_val:]]
    if standardize:
        density.fit_standardization(train.get(keys.observation), train.get(keys.action))

    optimizer = torch.optim.Adam(density.parameters(), lr=lr)
    result = DensityFitResult()
    best_state, best_val = None, math.inf
    bar = tqdm(range(epochs), desc=f"fit {type(density).__name__}", disable=not progress)
    with torch.random.fork_rng(devices=[device] if device.type == "cuda" else []):
        torch.manual_seed(int(seed))
        for epoch in bar:
            density.train()
            order = torch.randperm(train.shape[0], generator=generator).to(device)
            total, count = 0.0, 0
            for start in range(0, train.shape[0], batch_size):
                batch = train[order[start : start + batch_size]]
                loss = _loss_value(loss_module, batch)
                if not torch.isfinite(loss):
                    raise FloatingPointError(
                        f"The density loss became {loss.item()} at epoch {epoch}; lower the learning rate."
                    )
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
                total += loss.item() * batch.shape[0]
                count += batch.shape[0]
            result.train_loss.append(total / count)
            density.eval()
            if n_val:
                val_loss = _loss_value(loss_module, val).item()
                result.validation_loss.append(val_loss)
                if val_loss < best_val:
                    best_val, result.best_epoch = val_loss, epoch
                    best_state = copy.deepcopy(density.state_dict())
                bar.set_postfix(train=f"{result.train_loss[-1]:.3f}", val=f"{val_loss:.3f}")
            else:
                bar.set_postfix(train=f"{result.train_loss[-1]:.3f}")
    if best_state is not None:
        density.load_state_dict(best_state)
    else:
        result.best_epoch = epochs - 1
    density.eval()
    logger.info(
        "fitted %s: train loss %.4f, best epoch %d", type(density).__name__, result.train_loss[-1], result.best_epoch
    )
    return result
