"""The parts of a tanh-Gaussian SAC actor, and its reparameterised sample in closed form."""
from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from tensordict.nn import NormalParamExtractor
from tensordict.utils import NestedKey
from torch import nn
from torchrl.modules import TanhNormal

__all__ = ["TanhNormalActorParts", "tanh_normal_actor_parts", "tanh_normal_rsample", "flatten_layers"]

_PARAMETER_FREE_OK = "parameter-free modules (activations, NormalParamExtractor, a Standardizer)"


def flatten_layers(module: nn.Module, prefix: str, owner: str, fallback: str) -> list[tuple[str, nn.Module]]:
    """The leaf modules of a Sequential/MLP tree in call order, with their dotted names.

    Leaves must be ``nn.Linear`` or parameter-free; anything else raises a ``ValueError``
    that names the layer and says to use ``fallback`` instead.
    """
    if isinstance(module, nn.Sequential):  # torchrl's MLP is a Sequential that concatenates its inputs
        out = []
        for name, child in module.named_children():
            out += flatten_layers(child, f"{prefix}.{name}" if prefix else name, owner, fallback)
        return out
    if isinstance(module, nn.Linear) or not any(True for _ in module.parameters()):
        return [(prefix, module)]
    raise ValueError(
        f"The fast path computes the {owner} as a chain of nn.Linear layers and {_PARAMETER_FREE_OK}, "
        f"but {prefix or 'it'} is a {type(module).__name__} with parameters; use {fallback}."
    )


@dataclass
class TanhNormalActorParts:
    """What the fast paths need of a :func:`~torchrl_ndi.agents.make_sac_actor`-style actor.

    Attributes:
        backbone: the ``observation -> (loc, scale)`` module (the actor's own, same parameters).
        backbone_name: its dotted name inside the actor (the prefix of its parameter keys).
        layers: the backbone's leaves in call order, ``(dotted name, module)``; the last one is
            the :class:`~tensordict.nn.NormalParamExtractor`.
        observation_key: the key the actor reads.
        action_key: the key the actor writes.
        low, high: the action bounds of its :class:`~torchrl.modules.TanhNormal`.
    """

    backbone: nn.Module
    backbone_name: str
    layers: list[tuple[str, nn.Module]]
    observation_key: NestedKey
    action_key: NestedKey
    low: torch.Tensor
    high: torch.Tensor

    def affine(self, device: torch.device | str | None = None) -> tuple[torch.Tensor, torch.Tensor] | None:
        """``((high + low) / 2, (high - low) / 2)`` on ``device``, or ``None`` for ``[-1, 1]`` bounds."""
        if bool(((self.high == 1.0) & (self.low == -1.0)).all()):
            return None
        return ((self.high + self.low) / 2).to(device), ((self.high - self.low) / 2).to(device)


def tanh_normal_actor_parts(actor: nn.Module, *, fallback: str) -> TanhNormalActorParts:
    """Checks that ``actor`` is a ProbabilisticActor over a TanhNormal and returns its parts.

    Raises:
        ValueError: the actor has another structure; the message says to use ``fallback``.
    """
    modules = getattr(actor, "module", None)  # ProbabilisticActor: [TensorDictModule(backbone), distribution]
    parts = list(modules) if isinstance(modules, nn.ModuleList) else []
    if len(parts) != 2 or list(getattr(parts[0], "out_keys", [])) != ["loc", "scale"]:
        raise ValueError("The fast path needs a ProbabilisticActor with one module writing ('loc', 'scale'), "
                         f"as make_sac_actor builds; use {fallback}.")
    dist_class = getattr(parts[1], "distribution_class", None)
    if dist_class is not TanhNormal:
        raise ValueError(f"The fast path needs a TanhNormal actor, got {getattr(dist_class, '__name__', dist_class)};"
                         f" use {fallback}.")
    kwargs = dict(parts[1].distribution_kwargs)
    if kwargs.get("tanh_loc", False) or not kwargs.get("safe_tanh", True):
        raise ValueError("The fast path follows TanhNormal(tanh_loc=False, safe_tanh=True), as make_sac_actor "
                         f"builds; use {fallback}.")
    inner = parts[0]
    if len(inner.in_keys) != 1:
        raise ValueError(f"The fast path needs an actor that reads one key, got {inner.in_keys}; use {fallback}.")
    layers = flatten_layers(inner.module, "", "actor", fallback)
    if not layers or not isinstance(layers[-1][1], NormalParamExtractor):
        raise ValueError(f"The fast path needs an actor backbone that ends in a NormalParamExtractor; use {fallback}.")
    name = next(n for n, m in actor.named_modules() if m is inner.module)
    low = torch.as_tensor(kwargs.get("low", -1.0), dtype=torch.float32)
    high = torch.as_tensor(kwargs.get("high", 1.0), dtype=torch.float32)
    return TanhNormalActorParts(inner.module, name, layers, inner.in_keys[0], parts[1].out_keys[0], low, high)


def tanh_normal_rsample(
    loc: torch.Tensor, scale: torch.Tensor, noise: torch.Tensor, affine: tuple[torch.Tensor, torch.Tensor] | None
) -> tuple[torch.Tensor, torch.Tensor]:
    """TorchRL's ``TanhNormal(loc, scale, low, high).rsample_and_log_prob()`` for a given ``noise``.

    ``affine`` is :meth:`TanhNormalActorParts.affine` (``None`` for bounds of ``[-1, 1]``).

    ``pre = loc + scale * noise``; the action is SafeTanh's ``clamp(tanh(pre), +-(1 - eps))``
    mapped affinely onto ``[low, high]``; the log-probability is the Normal's minus
    ``log |d tanh / d pre| = 2 (log 2 - pre - softplus(-2 pre))`` and the affine map's
    ``log((high - low) / 2)``, summed over the action dimension.
    """
    pre = loc + scale * noise
    eps = torch.finfo(pre.dtype).resolution
    action = pre.tanh().clamp(-1 + eps, 1 - eps)
    # the Normal's log-density of pre is -noise^2 / 2 - log scale - log sqrt(2 pi)
    log_prob = -0.5 * noise.pow(2) - scale.log() - 0.5 * math.log(2 * math.pi)
    log_prob = (log_prob - 2.0 * (math.log(2.0) - pre - nn.functional.softplus(-2.0 * pre))).sum(-1)
    if affine is not None:
        mid, half = affine
        action = mid + half * action
        log_prob = log_prob - half.log().expand_as(pre).sum(-1)
    return action, log_prob
