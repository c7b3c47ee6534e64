"""The mutual-information reward ``r_f`` of the SAELBO (NDI, Theorem 2) as a TorchRL transform."""
from __future__ import annotations

import math

import torch
from tensordict import TensorDictBase
from tensordict.utils import NestedKey

from torchrl_ndi.transforms.critics import MICritic
from torchrl_ndi.transforms.reward_term import RewardMode, RewardTermTransform, next_key

__all__ = ["MIReward", "mi_reward_terms"]


def mi_reward_terms(
    critic: MICritic,
    states: torch.Tensor,
    next_states: torch.Tensor,
    *,
    gamma: float,
    marginal_states: torch.Tensor | None = None,
    marginal_next_states: torch.Tensor | None = None,
) -> torch.Tensor:
    """``r_f`` for each transition of a flat batch (Kim et al., NeurIPS 2021, Eq. 8).

    ``r_f(s_t, s_{t+1}) = gamma f(s_t, s_{t+1}) - (gamma / e) (E[exp f(s~_t, s_{t+1})] + E[exp f(s_t, s~_{t+1})])``.

    Without ``marginal_*`` the expectations are leave-one-out means over the *other*
    transitions of the batch (``j != i``), an unbiased estimate when the batch is drawn
    from the policy's own data. With them, the means run over the given samples.

    Args:
        critic: the critic ``f``.
        states: ``s_t``, shape ``[B, D]``.
        next_states: ``s_{t+1}``, shape ``[B, D]``.

    Returns:
        ``r_f`` of shape ``[B]``.
    """
    if marginal_states is None:
        b = states.shape[0]
        if b < 2:
            raise ValueError(
                "The MI reward estimates its marginal expectations from the other transitions of "
                f"the batch, which needs at least 2 transitions; got {b}."
            )
        f = critic.pairwise(states, next_states)  # [j, i] = f(s_j, s'_i)
        joint = f.diagonal()  # f(s_i, s'_i)
        exp_f = f.exp()
        diag = exp_f.diagonal()
        over_states = (exp_f.sum(0) - diag) / (b - 1)  # E_{s~}[exp f(s~, s'_i)]
        over_next = (exp_f.sum(1) - diag) / (b - 1)  # E_{s~'}[exp f(s_i, s~')]
    else:
        joint = critic(states, next_states)
        over_states = critic.pairwise(marginal_states, next_states).exp().mean(0)
        over_next = critic.pairwise(states, marginal_next_states).exp().mean(-1)
    return gamma * joint - (gamma / math.e) * (over_states + over_next)


class MIReward(RewardTermTransform):
    """Adds ``lambda_f * r_f(s_t, s_{t+1})``, the MI term of the SAELBO, to the reward.

    Theorem 2 of Kim et al. ("Imitation with Neural Density Models", NeurIPS 2021)
    splits the gradient of the state-action entropy lower bound (SAELBO) into a policy
    entropy reward ``r_pi`` (handled by SAC's entropy bonus) and this reward, Eq. 8::

        r_f = gamma f(s_t, s_{t+1}) - (gamma / e) E[exp f(s~_t, s_{t+1}) + exp f(s_t, s~_{t+1})]

    where ``s~_t, s~_{t+1}`` are drawn from the imitator's own state marginals. Where
    those come from depends on how the transform is used:

    * on a replay buffer (the idiomatic place): from the *other* transitions of the
      sampled batch (leave-one-out means), i.e. the policy's recent occupancy;
    * on an env (``TransformedEnv``): from a FIFO memory of the last ``memory_size``
      transitions the env produced (the transition itself when the memory is empty).

    ``lambda_f = 0`` adds exactly zero (the critic is not evaluated).

    Args:
        critic: an :class:`~torchrl_ndi.transforms.MICritic` (fixed
            :class:`~torchrl_ndi.transforms.GaussianKernelCritic` by default in NDI,
            :class:`~torchrl_ndi.transforms.LearnedCritic` optionally).

    Keyword Args:
        lambda_f: weight of the MI reward; the paper uses ``0.005`` on MuJoCo. Default ``0.005``.
        gamma: the discount of Eq. 8 (use SAC's). Default ``0.99``.
        observation_key: the state key (``s_t`` at the root, ``s_{t+1}`` under ``"next"``).
        out_key: the reward entry, inside ``"next"``. Default ``"reward"``.
        mode: :class:`~torchrl_ndi.transforms.RewardMode`; default ``"add"``, to sum with the
            density reward written before it.
        memory_size: size of the env-path memory of recent transitions. Default ``1024``.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> from torchrl_ndi.transforms import GaussianKernelCritic, MIReward
        >>> t = MIReward(GaussianKernelCritic(3), lambda_f=0.1)
        >>> batch = TensorDict(observation=torch.randn(8, 3),
        ...                    next=TensorDict(observation=torch.randn(8, 3), reward=torch.zeros(8, 1), batch_size=[8]),
        ...                    batch_size=[8])
        >>> t(batch)["next", "reward"].shape
        torch.Size([8, 1])
    """

    def __init__(
        self,
        critic: MICritic,
        *,
        lambda_f: float = 0.005,
        gamma: float = 0.99,
        observation_key: NestedKey = "observation",
        out_key: NestedKey = "reward",
        mode: RewardMode | str = RewardMode.ADD,
        memory_size: int = 1024,
    ) -> None:
        if not isinstance(critic, MICritic):
            raise TypeError(f"critic must be an MICritic, got {type(critic).__name__}.")
        if lambda_f < 0:
            raise ValueError(f"lambda_f must be >= 0, got {lambda_f}.")
        if not 0 <= gamma <= 1:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}.")
        if memory_size < 1:
            raise ValueError(f"memory_size must be >= 1, got {memory_size}.")
        super().__init__(in_keys=[observation_key, next_key(observation_key)], out_key=out_key, mode=mode)
        self.critic = critic
        self.lambda_f = float(lambda_f)
        self.gamma = float(gamma)
        self.observation_key = observation_key
        self.memory_size = int(memory_size)
        self.register_buffer("_memory_states", torch.zeros(0, critic.state_dim), persistent=False)
        self.register_buffer("_memory_next", torch.zeros(0, critic.state_dim), persistent=False)

    def _term(self, states, next_states, **marginals) -> torch.Tensor:
        batch_shape = states.shape[:-1]
        if self.lambda_f == 0.0:
            return torch.zeros(*batch_shape, 1, device=states.device, dtype=states.dtype)
        with torch.no_grad():
            r_f = mi_reward_terms(
                self.critic,
                states.reshape(-1, states.shape[-1]),
                next_states.reshape(-1, next_states.shape[-1]),
                gamma=self.gamma,
                **marginals,
            )
        return (self.lambda_f * r_f).reshape(*batch_shape, 1)

    def term(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> torch.Tensor:
        """Replay-buffer path: marginals from the other transitions of the batch."""
        return self._term(self.read(tensordict, self.observation_key), self.read(next_tensordict, self.observation_key))

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        """Env path: marginals from the FIFO memory of recent transitions."""
        states = self.read(tensordict, self.observation_key)
        next_states = self.read(next_tensordict, self.observation_key)
        flat_s = states.reshape(-1, states.shape[-1])
        flat_n = next_states.reshape(-1, next_states.shape[-1])
        if self._memory_states.shape[0]:
            marginals = {"marginal_states": self._memory_states, "marginal_next_states": self._memory_next}
        elif flat_s.shape[0] > 1:
            marginals = {}
        else:
            marginals = {"marginal_states": flat_s, "marginal_next_states": flat_n}
        term = self._term(states, next_states, **marginals)
        self._memory_states = torch.cat([self._memory_states.to(flat_s), flat_s.detach()])[-self.memory_size :]
        self._memory_next = torch.cat([self._memory_next.to(flat_n), flat_n.detach()])[-self.memory_size :]
        self._write(next_tensordict, term)
        return next_tensordict

    def extra_repr(self) -> str:
        return f"lambda_f={self.lambda_f}, gamma={self.gamma}, mode={self.mode.value}"
