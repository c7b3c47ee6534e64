"""Minibatch fitting of a loss module on a fixed dataset, with a validation split."""
from __future__ import annotations

import copy
import logging
import math
from dataclasses import dataclass, field
from typing import Iterable

import torch
from tensordict import TensorDictBase
from torch import nn
from tqdm.auto import tqdm

__all__ = ["FitResult", "fit_loss_module"]

logger = logging.getLogger(__name__)


@dataclass
class FitResult:
    """What a fit measured.

    Attributes:
        train_loss: mean training loss per epoch.
        validation_loss: validation loss per epoch (empty without a validation split).
        best_epoch: the epoch whose weights were kept (lowest validation loss, or the last).
        stopped_early: ``True`` when ``patience`` ended the fit before ``epochs``.
        updates: gradient steps taken (optimizer steps over all epochs run).
    """

    train_loss: list[float] = field(default_factory=list)
    validation_loss: list[float] = field(default_factory=list)
    best_epoch: int = -1
    stopped_early: bool = False
    updates: int = 0


def _total_loss(loss_module: nn.Module, batch: TensorDictBase) -> torch.Tensor:
    out = loss_module(batch)
    return sum(v for k, v in out.items() if k.startswith("loss_"))


def split_data(data: TensorDictBase, validation_fraction: float, generator: torch.Generator):
    """``(train, validation)`` by a random permutation; raises if the split leaves too little."""
    if not 0.0 <= validation_fraction < 1.0:
        raise ValueError(f"validation_fraction must be in [0, 1), got {validation_fraction}.")
    n = data.shape[0]
    perm = torch.randperm(n, generator=generator).to(data.device)
    n_val = int(math.floor(n * validation_fraction))
    if validation_fraction > 0 and n - n_val < 2:
        raise ValueError(f"Only {n} samples: too few to hold out {validation_fraction:.0%} for validation.")
    return data[perm[n_val:]], data[perm[:n_val]]


def fit_loss_module(
    loss_module: nn.Module,
    train: TensorDictBase,
    validation: TensorDictBase | None,
    *,
    parameters: Iterable[nn.Parameter],
    state_module: nn.Module,
    epochs: int,
    batch_size: int,
    lr: float,
    seed: int,
    patience: int | None = None,
    min_updates: int = 0,
    progress: bool = True,
    desc: str = "fit",
) -> FitResult:
    """Adam on the sum of the ``loss_*`` entries of ``loss_module`` over minibatches of ``train``.

    Keeps the ``state_module`` weights of the epoch with the lowest validation loss (the
    last epoch's without validation data); with ``patience``, stops after that many epochs
    without improvement. Seeds the batch order and the loss's random draws with ``seed``.
    A stop that keeps the first epoch's weights is logged as a warning: it usually means
    the validation set is too small to show progress, not that the fit is done.

    ``min_updates`` is a budget in gradient steps, not epochs: on a small ``train``, where an
    epoch is a single batch, ``epochs`` is raised to reach it, and ``patience`` cannot end the
    fit before it. An epoch-counted budget or patience otherwise shrinks with the data set
    (50 pairs: one Adam step an epoch, so a patience of 20 epochs is 20 steps).
    """
    if epochs < 1 or batch_size < 1:
        raise ValueError(f"epochs and batch_size must be >= 1, got {epochs} and {batch_size}.")
    if patience is not None and patience < 1:
        raise ValueError(f"patience must be >= 1 or None, got {patience}.")
    if min_updates < 0:
        raise ValueError(f"min_updates must be >= 0, got {min_updates}.")
    if train.shape[0] < 1:
        raise ValueError("train is empty: there is nothing to fit.")
    per_epoch = math.ceil(train.shape[0] / batch_size)
    if epochs * per_epoch < min_updates:
        logger.info("%s: %d epochs of %d batch(es) are fewer than min_updates=%d: fitting %d epochs", desc, epochs,
                    per_epoch, min_updates, math.ceil(min_updates / per_epoch))
        epochs = math.ceil(min_updates / per_epoch)
    device = train.device if train.device is not None else torch.device("cpu")
    generator = torch.Generator().manual_seed(int(seed))
    optimizer = torch.optim.Adam(parameters, lr=lr)
    result = FitResult()
    best_state, best_val, since_best = None, math.inf, 0
    has_val = validation is not None and validation.shape[0] > 0
    bar = tqdm(range(epochs), desc=desc, disable=not progress)
    with torch.random.fork_rng(devices=[device] if device.type == "cuda" else []):
        torch.manual_seed(int(seed))
        for epoch in bar:
            state_module.train()
            order = torch.randperm(train.shape[0], generator=generator).to(device)
            total, count = 0.0, 0
            for start in range(0, train.shape[0], batch_size):
                batch = train[order[start : start + batch_size]]
                loss = _total_loss(loss_module, batch)
                if not torch.isfinite(loss):
                    raise FloatingPointError(f"The loss became {loss.item()} at epoch {epoch}; lower the learning rate.")
                optimizer.zero_grad(set_to_none=True)
                loss.backward()
                optimizer.step()
                result.updates += 1
                total += loss.item() * batch.shape[0]
                count += batch.shape[0]
            result.train_loss.append(total / count)
            state_module.eval()
            if not has_val:
                bar.set_postfix(train=f"{result.train_loss[-1]:.3f}")
                continue
            val_loss = _total_loss(loss_module, validation).item()
            result.validation_loss.append(val_loss)
            bar.set_postfix(train=f"{result.train_loss[-1]:.3f}", val=f"{val_loss:.3f}")
            if val_loss < best_val:
                best_val, result.best_epoch, since_best = val_loss, epoch, 0
                best_state = copy.deepcopy(state_module.state_dict())
            else:
                since_best += 1
                if patience is not None and since_best >= patience and (epoch + 1) * per_epoch >= min_updates:
                    result.stopped_early = True
                    break
    if best_state is not None:
        state_module.load_state_dict(best_state)
    else:
        result.best_epoch = len(result.train_loss) - 1
    if result.stopped_early and result.best_epoch == 0:
        logger.warning(
            "%s: the validation loss (%d samples) never improved on the first epoch's, so the weights kept are "
            "those after one epoch. A held-out share this small can plateau while the fit still improves: "
            "raise patience or min_updates, or pass patience=None to run all %d epochs.", desc,
            validation.shape[0], epochs)
    state_module.eval()
    logger.info("%s: train loss %.4f, best epoch %d", desc, result.train_loss[-1], result.best_epoch)
    return result
