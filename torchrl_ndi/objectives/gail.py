"""GAIL's discriminator loss on logits, with an optional per-sample gradient penalty."""
from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import dispatch
from tensordict.utils import NestedKey
from torch.nn import functional as F
from torchrl.objectives import LossModule

from torchrl_ndi.nn.state_action_mlp import StateActionMLP
from torchrl_ndi.objectives.gradient_penalty import interpolated_gradient_penalty
from torchrl_ndi.objectives.state_action_loss import read_loss_input

__all__ = ["GAILDiscriminatorLoss"]


class GAILDiscriminatorLoss(LossModule):
    """Binary cross-entropy of a discriminator ``D(s, a)`` (a logit): expert = 1, policy = 0.

    GAIL (Ho & Ermon, 2016), the adversarial baseline of Kim et al. (NeurIPS 2021), with SAC
    as the learner. The input tensordict holds a policy batch at the root and an equally
    sized expert batch under ``"expert"``.

    TorchRL ships :class:`~torchrl.objectives.GAILLoss`; it is not reused because it applies
    ``BCELoss`` to probabilities (a sigmoid inside the network saturates and loses
    precision where ``log(1 - D)`` matters most; ``BCEWithLogits`` is the stable form) and
    its gradient penalty draws the interpolation weight per element rather than per sample,
    which interpolates to points on neither segment between an expert and a policy pair.

    Args:
        discriminator: a :class:`~torchrl_ndi.agents.StateActionMLP` with one output.

    Keyword Args:
        gradient_penalty: weight of ``E[(||grad D(x_hat)|| - 1)^2]`` on per-sample
            interpolates ``x_hat`` (Gulrajani et al., 2017); ``0`` disables it. Default ``0``
            (appendix B: regularising the discriminator did not help GAIL).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.agents import StateActionMLP
        >>> from torchrl_ndi.objectives import GAILDiscriminatorLoss
        >>> loss = GAILDiscriminatorLoss(StateActionMLP(3, 1, hidden_sizes=(8,)), gradient_penalty=10.0)
        >>> pairs = lambda: TensorDict(observation=torch.randn(6, 3), action=torch.randn(6, 1), batch_size=[6])
        >>> batch = pairs(); batch["expert"] = pairs()
        >>> sorted(loss(batch).keys())
        ['expert_accuracy', 'loss_discriminator', 'loss_gradient_penalty', 'policy_accuracy']
    """

    @dataclass
    class _AcceptedKeys:
        """Configurable tensordict keys.

        Attributes:
            observation (NestedKey): policy observation. Defaults to ``"observation"``.
            action (NestedKey): policy action. Defaults to ``"action"``.
            expert_observation (NestedKey): Defaults to ``("expert", "observation")``.
            expert_action (NestedKey): Defaults to ``("expert", "action")``.
        """

        observation: NestedKey = "observation"
        action: NestedKey = "action"
        expert_observation: NestedKey = ("expert", "observation")
        expert_action: NestedKey = ("expert", "action")

    default_keys = _AcceptedKeys

    def __init__(self, discriminator: StateActionMLP, *, gradient_penalty: float = 0.0) -> None:
        super().__init__()
        if gradient_penalty < 0:
            raise ValueError(f"gradient_penalty must be >= 0, got {gradient_penalty}.")
        self.discriminator = discriminator
        self.gradient_penalty = float(gradient_penalty)

    @property
    def in_keys(self):
        k = self.tensor_keys
        return [k.observation, k.action, k.expert_observation, k.expert_action]

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass

    @dispatch
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        hint = "The loss takes a policy batch at the root and an expert batch under 'expert': set batch['expert'] = expert_batch."
        obs, act, e_obs, e_act = (read_loss_input(self, tensordict, name, hint=hint)
                                  for name in ("observation", "action", "expert_observation", "expert_action"))
        logit_policy = self.discriminator(obs, act)
        logit_expert = self.discriminator(e_obs, e_act)
        loss = F.binary_cross_entropy_with_logits(logit_expert, torch.ones_like(logit_expert)) + \
            F.binary_cross_entropy_with_logits(logit_policy, torch.zeros_like(logit_policy))
        out = {
            "loss_discriminator": loss,
            "expert_accuracy": (logit_expert > 0).float().mean().detach(),
            "policy_accuracy": (logit_policy < 0).float().mean().detach(),
        }
        if self.gradient_penalty > 0:
            n = min(obs.shape[0], e_obs.shape[0])
            penalty = interpolated_gradient_penalty(self.discriminator, (e_obs[:n], e_act[:n]), (obs[:n], act[:n]))
            out["loss_gradient_penalty"] = self.gradient_penalty * penalty
        return TensorDict(out, batch_size=[])
