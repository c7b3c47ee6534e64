"""The last step of every run: the same final evaluation for every method, saved with the policy."""
from __future__ import annotations

import logging
import os
from pathlib import Path

from torchrl.envs import EnvBase
from torchrl.modules import ProbabilisticActor

from torchrl_ndi.atomic_io import atomic_torch_save
from torchrl_ndi.experts.store import available_experts, load_expert_policy
from torchrl_ndi.metrics.imitation_kl import expected_policy_kl
from torchrl_ndi.metrics.random_policy import StandardNormalPolicy
from torchrl_ndi.training.evaluation import evaluate_policy

__all__ = ["finish_run"]

log = logging.getLogger(__name__)


def finish_run(
    env: EnvBase,
    actor: ProbabilisticActor,
    *,
    env_id: str,
    run_dir: str | os.PathLike,
    frames: int,
    episodes: int,
    max_steps: int,
    **extra,
) -> dict:
    """Evaluates ``actor`` as every method is evaluated and writes ``run_dir/final_policy.pt``.

    * Task performance: the deterministic policy's return on the true env reward over
      ``episodes`` episodes (mean and std).
    * Imitation performance (Kim et al., NeurIPS 2021, Tables 6-7), where ``env_id`` has a
      shipped expert: ``E_{s ~ pi}[KL(pi(.|s) || pi_E(.|s))]`` on the states the (stochastic)
      imitator visits, analytic for tanh-Gaussians, and the same quantity for the random
      policy :class:`~torchrl_ndi.metrics.StandardNormalPolicy` (pre-squash ``N(0, I)``) on its
      own states; their ratio is the normalised KL (``0``: the expert's conditionals; ``1``:
      no closer than random).

    Returns the metrics saved beside the actor's ``state_dict`` (``extra`` is saved too).
    """
    final = evaluate_policy(env, actor, num_episodes=episodes, max_steps=max_steps)
    metrics = {"frames": int(frames), "eval_return": final.mean_return, "eval_return_std": final.std_return,
               "eval_episodes": int(episodes), **extra}
    if env_id in available_experts():
        expert = load_expert_policy(env_id, device=next(actor.parameters()).device)
        kl = expected_policy_kl(actor, expert, env, episodes=episodes, max_steps=max_steps)
        kl_random = expected_policy_kl(StandardNormalPolicy(actor), expert, env, episodes=episodes,
                                       max_steps=max_steps)
        metrics.update(imitation_kl=kl, random_kl=kl_random, imitation_kl_normalized=kl / kl_random)
    log.info("final eval return %.2f +- %.2f over %d episodes%s", final.mean_return, final.std_return, episodes,
             f", normalised imitation KL {metrics['imitation_kl_normalized']:.3f}" if "imitation_kl" in metrics else "")
    atomic_torch_save({"actor": actor.state_dict(), **metrics}, Path(run_dir) / "final_policy.pt")
    return metrics
