"""Phase 1 of NDI: fitting a density model to expert state-action pairs."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase
from torchrl.objectives import LossModule

from torchrl_ndi.data.demonstrations import validate_transitions
from torchrl_ndi.density.base import DensityModel
from torchrl_ndi.density.ebm import EnergyModel
from torchrl_ndi.density.made import MADE
from torchrl_ndi.objectives.density_nll import DensityNLLLoss
from torchrl_ndi.objectives.denoising_score_matching import DenoisingScoreMatchingLoss
from torchrl_ndi.objectives.score_matching import SlicedScoreMatchingLoss
from torchrl_ndi.training.supervised import FitResult, fit_loss_module, split_data

__all__ = ["DENSITY_MODELS", "fit_density", "make_density_loss"]

#: The density models :func:`make_density_loss` builds, by name.
DENSITY_MODELS = ("made", "ebm")


def make_density_loss(
    model: str,
    observation_dim: int,
    action_dim: int,
    *,
    hidden_sizes: tuple[int, ...] = (256, 256),
    num_components: int = 1,
    spectral_norm: bool = True,
    ssm_variant: str = "ssm_vr",
    dsm_noise: float | None = None,
    device: str | torch.device | None = None,
) -> DensityNLLLoss | SlicedScoreMatchingLoss | DenoisingScoreMatchingLoss:
    """A fresh density model and its phase-1 loss: MADE with maximum likelihood, or the EBM with
    sliced score matching (Kim et al., NeurIPS 2021, appendix B) or, with ``dsm_noise``, denoising
    score matching; the model is ``.density``.

    Args:
        model: ``"made"`` or ``"ebm"`` (:data:`DENSITY_MODELS`).
        observation_dim, action_dim: sizes of ``s`` and ``a``.

    Keyword Args:
        hidden_sizes: hidden layers of either model. Default ``(256, 256)``.
        num_components: MADE only: Gaussians per conditional. Default ``1``.
        spectral_norm: spectral normalisation on every layer. Default ``True``.
        ssm_variant: EBM only: the sliced score-matching variant. Default ``"ssm_vr"``.
        dsm_noise: EBM only: fit by :class:`~torchrl_ndi.objectives.DenoisingScoreMatchingLoss` at this
            noise (expert standard deviations) instead of sliced score matching. Default ``None`` (the
            paper's sliced score matching).
        device: where the model lives. Default: torch's default device.

    Examples:
        >>> from torchrl_ndi.training import make_density_loss
        >>> loss = make_density_loss("ebm", 3, 1, hidden_sizes=(16, 16))
        >>> type(loss).__name__, type(loss.density).__name__
        ('SlicedScoreMatchingLoss', 'EnergyModel')
    """
    hidden_sizes = tuple(hidden_sizes)
    if dsm_noise is not None and model != "ebm":
        raise ValueError(f"dsm_noise is for the energy model (model='ebm'); MADE is fitted by maximum likelihood, "
                         f"got model={model!r}, dsm_noise={dsm_noise}. Leave it unset (null).")
    if model == "made":
        density = MADE(observation_dim, action_dim, hidden_sizes=hidden_sizes, num_components=num_components,
                       spectral_norm=spectral_norm).to(device)
        return DensityNLLLoss(density)
    if model == "ebm":
        density = EnergyModel(observation_dim, action_dim, hidden_sizes=hidden_sizes,
                              spectral_norm=spectral_norm).to(device)
        if dsm_noise is not None:
            return DenoisingScoreMatchingLoss(density, noise_std=dsm_noise)
        return SlicedScoreMatchingLoss(density, variant=ssm_variant)
    raise ValueError(f"model must be one of {DENSITY_MODELS}, got {model!r}.")


def fit_density(
    loss_module: LossModule,
    demonstrations: TensorDictBase,
    *,
    epochs: int = 200,
    min_updates: int = 0,
    batch_size: int = 256,
    lr: float = 1e-4,
    gain_lr: float = 1e-2,
    validation_fraction: float = 0.1,
    seed: int = 0,
    standardize: bool = True,
    progress: bool = True,
) -> FitResult:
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
        min_updates: at least this many gradient steps: on a small training split, where one
            epoch is a single batch, ``epochs`` is raised to reach them. Default ``0`` (the
            epochs alone); ``examples/ndi_sac.py`` uses ``800``, what the paper's 200 epochs are on
            one 1000-step demonstration (900 training pairs, 4 batches of 256 an epoch), so that a
            short demonstration (PointReach's 50 steps: 1 batch an epoch) is not fitted with a
            quarter of that budget.
        batch_size: pairs per gradient step.
        lr: Adam learning rate.
        gain_lr: Adam learning rate of the model's
            :meth:`~torchrl_ndi.density.DensityModel.sharpness_parameters` (an EBM's output
            log-gain); default ``1e-2``, so that one scalar can reach the data's scale within the
            paper's budget (see :class:`~torchrl_ndi.density.EnergyModel`). Models without such
            parameters (MADE) ignore it.
        validation_fraction: share of pairs held out, in ``[0, 1)``; ``0`` disables it.
        seed: seeds the split, the batch order and the model's random draws.
        standardize: set the model's standardisation from the training split.
        progress: show a progress bar.

    Returns:
        A :class:`~torchrl_ndi.training.FitResult` with the loss curves.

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
    if min_updates < 0:  # before any work: a bad budget must not leave the model half-prepared
        raise ValueError(f"min_updates must be >= 0, got {min_updates}.")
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
    data = demonstrations.select(keys.observation, keys.action).to(density.loc.device)
    generator = torch.Generator().manual_seed(int(seed))
    train, val = split_data(data, validation_fraction, generator)
    if standardize:
        density.fit_standardization(train.get(keys.observation), train.get(keys.action))
    if not (lr > 0 and gain_lr > 0):
        raise ValueError(f"lr and gain_lr must be > 0, got lr={lr}, gain_lr={gain_lr}.")
    sharp = density.sharpness_parameters()
    groups = [{"params": [p for p in density.parameters() if all(p is not q for q in sharp)], "lr": lr}]
    if sharp:
        groups.append({"params": sharp, "lr": gain_lr})
    return fit_loss_module(
        loss_module, train, val, parameters=groups, state_module=density, epochs=epochs,
        batch_size=batch_size, lr=lr, seed=seed, min_updates=min_updates, progress=progress,
        desc=f"fit {type(density).__name__}",
    )
