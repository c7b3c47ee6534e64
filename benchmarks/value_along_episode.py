"""What a run's SAC critic expects along an episode, against what the episode then paid (issue 15).

Loads a run folder's checkpoint (``checkpoint.pt``: the current actor and Q-networks, not the best
policy), rolls out the actor's mean action on the task and scores each step with the run's own
reward, rebuilt from its config and ``density.pt`` as ``examples/ndi_sac.py`` builds it. At a few
steps it puts the critic's ``Q(s_t, a_t)`` (the smaller of the two) beside the discounted reward
actually collected from ``t`` on, at the run's ``gamma``: ``0`` after a fall, and after a time
limit the critic's own value of the last state. A critic that matches the realised values while
the policy falls at the same step in every episode has seen the fall coming: the learner is not
fooled by its critic, it prefers the fall. The report also gives the share of the start's value
that a fall at step ``T`` gives up, ``gamma^T``, and what the episode's mean reward would have
been worth at the start over the time limit.

Usage::

    python benchmarks/value_along_episode.py /root/runs/ndi_hopper/<row>/Hopper-v5/ebm_seed2 \\
        --out benchmarks/results/value_along_episode/<row>_ebm_seed2.md
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.envs import make_env
from torchrl_ndi.training import SACAgent

sys.path.insert(0, str(Path(__file__).resolve().parent))
from policy_pose import run_reward  # noqa: E402
from sac_throughput import report_header  # noqa: E402


def discounted_to_go(rewards: torch.Tensor, gamma: float, *, terminated: bool, bootstrap: float = 0.0) -> torch.Tensor:
    """``G_t = r_t + gamma G_{t+1}`` for every step of one episode (``rewards``: shape ``[T]``).

    After the last step ``G`` is ``0`` when the episode ``terminated`` (an absorbing state worth
    nothing, the relative form's fall) and ``bootstrap`` (the value of the state it was cut at)
    when a time limit ended it.
    """
    if rewards.dim() != 1 or rewards.numel() == 0:
        raise ValueError(f"rewards must be one episode's non-empty [T] tensor, got shape {tuple(rewards.shape)}.")
    out = torch.empty_like(rewards, dtype=torch.float64)
    acc = 0.0 if terminated else float(bootstrap)
    for t in range(rewards.numel() - 1, -1, -1):
        acc = float(rewards[t]) + gamma * acc
        out[t] = acc
    return out


def critic_values(loss, td) -> torch.Tensor:
    """The smaller Q of the loss's Q-networks at ``td``'s ``(observation, action)``, shape ``[T]``."""
    values = []
    for params in loss.qvalue_network_params.unbind(0):
        with params.to_module(loss.qvalue_network):
            values.append(loss.qvalue_network(td.clone())["state_action_value"].reshape(-1))
    return torch.stack(values).min(0).values


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("run", type=Path, help="a run folder of examples/ndi_sac.py (checkpoint.pt, density.pt)")
    p.add_argument("--episodes", type=int, default=3)
    p.add_argument("--seed", type=int, default=123, help="the rollouts' env seed")
    p.add_argument("--max-steps", type=int, default=1000)
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    run = run_reward(args.run, max_steps=args.max_steps)  # the run's own reward, as examples/ndi_sac.py builds it
    env_id, gamma, reward = run.env_id, float(run.config["sac"]["gamma"]), run.transform
    env = make_env(env_id, seed=args.seed)
    agent = SACAgent.from_config(env, run.config["sac"])
    checkpoint = torch.load(args.run / "checkpoint.pt", weights_only=False)
    agent.loss.load_state_dict(checkpoint["objects"]["loss"])
    frames = checkpoint["counters"]["frames"]

    _, _, header = report_header("What the critic expects along an episode, and what the episode paid",
                                 "value_along_episode.py", threads=1)
    lines = header + ["", f"Run `{args.run}` at its checkpoint ({frames} env steps), {env_id}, gamma {gamma}; "
                          f"{args.episodes} deterministic episodes (env seed {args.seed}). Rewards are the run's own "
                          "(relative form: a fall is worth 0 from then on); Q is the smaller of the two critics.", ""]
    summary = ["| episode | steps | ended by | reward per step, mean | last 20 steps | Q at step 0 | realised at step 0 "
               "| gamma^T | the mean reward over the time limit, at step 0 |", "|---|---|---|---|---|---|---|---|---|"]
    detail = []
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for episode in range(args.episodes):
            td = env.rollout(args.max_steps, agent.actor, break_when_any_done=True)
            steps = td.shape[0]
            rewards = reward(td.clone())["next", "reward"].reshape(-1)
            q = critic_values(agent.loss, td)
            terminated = bool(td["next", "terminated"][-1])
            realised = discounted_to_go(rewards, gamma, terminated=terminated, bootstrap=float(q[-1]))
            mean = float(rewards.mean())
            horizon = mean * (1 - gamma ** args.max_steps) / (1 - gamma)
            summary.append(f"| {episode} | {steps} | {'termination' if terminated else 'time limit'} | {mean:.2f} | "
                           f"{float(rewards[-20:].mean()):.2f} | {float(q[0]):.1f} | {float(realised[0]):.1f} | "
                           f"{gamma ** steps:.3f} | {horizon:.1f} |")
            detail += ["", f"Episode {episode}:", "", "| step | Q | realised | reward |", "|---|---|---|---|"]
            points = sorted({t for t in (0, steps // 4, steps // 2, 3 * steps // 4, steps - 50, steps - 20,
                                         steps - 10, steps - 5, steps - 1) if 0 <= t < steps})
            detail += [f"| {t} | {float(q[t]):.1f} | {float(realised[t]):.1f} | {float(rewards[t]):.2f} |" for t in points]
    lines += summary + detail
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text("\n".join(lines) + "\n", args.out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
