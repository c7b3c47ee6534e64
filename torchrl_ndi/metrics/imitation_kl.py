"""Imitation performance (Tables 6-7): ``E_{s ~ pi}[KL(pi(.|s) || pi_E(.|s))]``, analytic."""
from __future__ import annotations

import torch
from tensordict import TensorDict
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type

__all__ = ["gaussian_kl", "policy_kl", "expected_policy_kl"]


def gaussian_kl(loc: torch.Tensor, scale: torch.Tensor, loc_e: torch.Tensor, scale_e: torch.Tensor) -> torch.Tensor:
    """KL of diagonal Gaussians ``N(loc, scale^2) || N(loc_e, scale_e^2)``, summed over the last dim."""
    var, var_e = scale**2, scale_e**2
    return (torch.log(scale_e / scale) + (var + (loc - loc_e) ** 2) / (2 * var_e) - 0.5).sum(-1)


@torch.no_grad()
def policy_kl(policy, expert, observation: torch.Tensor) -> torch.Tensor:
    """``KL(pi(.|s) || pi_E(.|s))`` per state for tanh-Gaussian TorchRL actors.

    Both policies squash a Gaussian with the same bijection (tanh and the same affine map
    to the action bounds), and KL is invariant under a shared bijection, so the KL of the
    tanh-Gaussians equals that of their pre-squash Gaussians, in closed form.
    """
    td = TensorDict(observation=observation, batch_size=observation.shape[:-1])
    p = policy.get_dist_params(td.clone())
    q = expert.get_dist_params(td.clone())
    return gaussian_kl(p["loc"], p["scale"], q["loc"], q["scale"])


@torch.no_grad()
def expected_policy_kl(policy, expert, env: EnvBase, *, episodes: int, max_steps: int) -> float:
    """``E_{s ~ pi}[KL(pi || pi_E)]`` on the states ``policy`` visits (sampled actions).

    For the paper's normalisation divide by the same quantity for a random policy; here the
    "random policy" is a tanh-Gaussian with pre-squash ``N(0, I)`` in every state (see
    :class:`~torchrl_ndi.metrics.StandardNormalPolicy`), which keeps the KL analytic.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}.")
    observations = []
    with set_exploration_type(ExplorationType.RANDOM):
        for _ in range(episodes):
            observations.append(env.rollout(max_steps, policy, break_when_any_done=True)["observation"].reshape(
                -1, env.observation_spec["observation"].shape[-1]))
    return policy_kl(policy, expert, torch.cat(observations)).mean().item()
