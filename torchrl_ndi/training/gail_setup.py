"""GAIL's discriminator, its optimiser and its reward, built from a script's ``discriminator`` block."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch
from tensordict import TensorDictBase
from torchrl.envs import Compose

from torchrl_ndi.nn.state_action_mlp import StateActionMLP
from torchrl_ndi.objectives import GAILDiscriminatorLoss
from torchrl_ndi.transforms import AbsorbingStateReward, DiscriminatorReward

__all__ = ["GAILDiscriminator"]


@dataclass
class GAILDiscriminator:
    """GAIL's learned reward (Ho & Ermon, 2016; a baseline of Kim et al., NeurIPS 2021): a discriminator of
    expert against policy pairs, the loss and Adam that train it, and the replay-buffer transform
    that scores every sampled batch with the *current* discriminator.

    Attributes:
        network: the discriminator, a :class:`~torchrl_ndi.nn.StateActionMLP` standardised by the expert's pairs.
        loss: its :class:`~torchrl_ndi.objectives.GAILDiscriminatorLoss`.
        optimizer: its Adam.
        reward: the :class:`~torchrl_ndi.transforms.DiscriminatorReward`.
        transform: ``reward``, followed by absorbing states at the reward's lower bound when asked.
    """

    network: StateActionMLP
    loss: GAILDiscriminatorLoss
    optimizer: torch.optim.Optimizer
    reward: DiscriminatorReward
    transform: Compose

    @classmethod
    def from_config(cls, discriminator: Mapping[str, Any], demonstrations: TensorDictBase, *, gamma: float,
                    device: torch.device | str = "cpu") -> GAILDiscriminator:
        """Reads ``hidden_sizes``, ``gradient_penalty``, ``lr``, ``reward_form`` and ``absorbing_states``
        (``examples/config/gail_sac.yaml`` documents each)."""
        obs_dim, act_dim = demonstrations["observation"].shape[-1], demonstrations["action"].shape[-1]
        network = StateActionMLP(obs_dim, act_dim, hidden_sizes=tuple(discriminator["hidden_sizes"])).to(device)
        network.fit_standardization(demonstrations["observation"], demonstrations["action"])
        loss = GAILDiscriminatorLoss(network, gradient_penalty=discriminator["gradient_penalty"])
        reward = DiscriminatorReward(network, form=discriminator["reward_form"])
        parts = [reward]
        if discriminator["absorbing_states"]:
            parts.append(AbsorbingStateReward(reward.min_reward, gamma=gamma))
        return cls(network=network, loss=loss, optimizer=torch.optim.Adam(network.parameters(), lr=discriminator["lr"]),
                   reward=reward, transform=Compose(*parts))

    def step(self, policy_batch: TensorDictBase, expert_batch: TensorDictBase) -> dict[str, torch.Tensor]:
        """One discriminator step of ``policy_batch`` against ``expert_batch``; returns its detached loss terms."""
        policy_batch.set("expert", expert_batch)
        out = self.loss(policy_batch)
        self.optimizer.zero_grad()
        sum(v for k, v in out.items() if k.startswith("loss_")).backward()
        self.optimizer.step()
        return {k: v.detach() for k, v in out.items()}
