"""The SAC agent of the off-policy scripts, built from their ``sac`` config block."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import torch
from torchrl.envs import EnvBase
from torchrl.modules import ProbabilisticActor, ValueOperator
from torchrl.objectives import SACLoss

from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
from torchrl_ndi.training.sac_updater import SACUpdater

__all__ = ["SACAgent"]


@dataclass
class SACAgent:
    """SAC's actor, Q-network, loss and updater, as NDI, GAIL, RED and the expert/oracle runs build them.

    Attributes:
        actor: the tanh-Gaussian actor (:func:`~torchrl_ndi.agents.make_sac_actor`).
        qvalue: the Q-network (:func:`~torchrl_ndi.agents.make_sac_qvalue`), duplicated by the loss.
        loss: :class:`~torchrl_ndi.objectives.FusedSACLoss` or TorchRL's ``SACLoss``
            (``sac.implementation``).
        updater: the :class:`~torchrl_ndi.training.SACUpdater` that steps it.
    """

    actor: ProbabilisticActor
    qvalue: ValueOperator
    loss: SACLoss
    updater: SACUpdater

    @classmethod
    def from_config(cls, env: EnvBase, sac: Mapping[str, Any], *, device: torch.device | str = "cpu") -> SACAgent:
        """Builds the agent for ``env``'s observation and action specs from a ``sac`` config block.

        Reads ``hidden_sizes``, ``critic_layer_norm``, ``gamma``, ``tau``, ``implementation``,
        ``matmul_dtype``, ``actor_lr``, ``critic_lr``, ``alpha_lr`` and ``optimizer_layout``
        (``examples/config/sac/continuous.yaml`` documents each).

        Examples:
            >>> from torchrl_ndi.envs import POINT_REACH_ID, make_env
            >>> from torchrl_ndi.training import SACAgent
            >>> sac = dict(hidden_sizes=[32, 32], critic_layer_norm=False, gamma=0.99, tau=0.005,
            ...            implementation="fused", matmul_dtype="float32", actor_lr=3e-4, critic_lr=3e-4,
            ...            alpha_lr=3e-4, optimizer_layout="joint")
            >>> agent = SACAgent.from_config(make_env(POINT_REACH_ID), sac)
            >>> type(agent.loss).__name__, sorted(agent.updater.optimizers())
            ('FusedSACLoss', ['sac_opt'])
        """
        obs_spec, action_spec = env.observation_spec["observation"], env.action_spec
        hidden = tuple(sac["hidden_sizes"])
        actor = make_sac_actor(obs_spec, action_spec, hidden_sizes=hidden, device=device)
        qvalue = make_sac_qvalue(obs_spec, action_spec, hidden_sizes=hidden, layer_norm=sac["critic_layer_norm"],
                                 device=device)
        loss, target_updater = make_sac_loss(actor, qvalue, gamma=sac["gamma"], tau=sac["tau"], action_spec=action_spec,
                                             implementation=sac["implementation"], matmul_dtype=sac["matmul_dtype"])
        updater = SACUpdater(loss, target_updater, actor_lr=sac["actor_lr"], critic_lr=sac["critic_lr"],
                             alpha_lr=sac["alpha_lr"], optimizer_layout=sac["optimizer_layout"])
        return cls(actor=actor, qvalue=qvalue, loss=loss, updater=updater)
