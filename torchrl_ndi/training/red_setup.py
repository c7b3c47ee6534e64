"""RED's phase 1 (a predictor of a frozen random network on the expert's pairs) and its reward, from the ``red`` block."""
from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.envs import Compose

from torchrl_ndi.nn.state_action_mlp import StateActionMLP
from torchrl_ndi.objectives import REDPredictorLoss
from torchrl_ndi.training.supervised import fit_loss_module, split_data
from torchrl_ndi.transforms import AbsorbingStateReward, SupportReward, median_sigma

__all__ = ["red_reward_from_config"]

log = logging.getLogger(__name__)


def red_reward_from_config(red: Mapping[str, Any], demonstrations: TensorDictBase, *, gamma: float, seed: int,
                           progress: bool = False,
                           device: torch.device | str = "cpu") -> tuple[Compose, StateActionMLP]:
    """Random Expert Distillation's reward (Wang et al., ICML 2019), the paper's baseline, fitted on ``demonstrations``.

    Phase 1 fits a predictor to a frozen random network (both :class:`~torchrl_ndi.nn.StateActionMLP`
    of ``red.hidden_sizes`` and ``red.embedding_dim`` outputs, standardised by the expert's pairs)
    for ``red.epochs`` with early stopping on a ``red.validation_fraction`` split; the reward is
    ``exp(-sigma ||f_hat - f||^2)`` (:class:`~torchrl_ndi.transforms.SupportReward`), ``sigma``
    from ``red.sigma`` or the median heuristic, with absorbing states at the reward's lower bound
    when ``red.absorbing_states``. Returns the reward transform and the predictor (to checkpoint).
    """
    obs_dim, act_dim = demonstrations["observation"].shape[-1], demonstrations["action"].shape[-1]
    hidden = tuple(red["hidden_sizes"])
    target = StateActionMLP(obs_dim, act_dim, out_features=red["embedding_dim"], hidden_sizes=hidden).to(device)
    predictor = StateActionMLP(obs_dim, act_dim, out_features=red["embedding_dim"], hidden_sizes=hidden).to(device)
    for net in (target, predictor):
        net.fit_standardization(demonstrations["observation"], demonstrations["action"])
    pairs = demonstrations.select("observation", "action")
    train, val = split_data(pairs, red["validation_fraction"], torch.Generator().manual_seed(seed))
    fit_loss_module(REDPredictorLoss(predictor, target), train, val, parameters=predictor.parameters(),
                    state_module=predictor, epochs=red["epochs"], batch_size=red["batch_size"], lr=red["lr"], seed=seed,
                    progress=progress, desc="fit RED predictor")
    sigma = red["sigma"] or median_sigma(predictor, target, demonstrations["observation"], demonstrations["action"])
    support = SupportReward(predictor, target, sigma=sigma)
    parts = [support]
    if red["absorbing_states"]:
        parts.append(AbsorbingStateReward(support.min_reward, gamma=gamma))
    log.info("RED sigma %.4g", sigma)
    return Compose(*parts), predictor
