"""How long is a demonstration's way out of the reset state, by two task-independent rules?

``demonstrations.skip_first_steps`` (off by default) drops each demonstration's first steps. On
Hopper-v5 with 50 steps dropped, MADE no longer rates the reset pose near the expert's lower
quartile and the first NDI+MADE learner left it (issue 15; ``standing_trap.md``). Before such a
skip could be a default, ``N`` would need a rule that holds on tasks we are not told of. This
script measures, on each task's first shipped (or built-in) demonstration, the two candidate
rules that need nothing of the task:

- **reset exit**: the first step whose state is more than ``--reset-z`` standard deviations
  (per coordinate) from the mean of ``--resets`` fresh resets of the env; the demonstration's
  time inside the reset distribution's neighbourhood.
- **recurrence**: the first step whose state comes back in the demonstration's second half:
  its nearest neighbour among the second half's states (coordinates scaled by the
  demonstration's own standard deviation, neighbours at least ``--lag`` steps apart) is no
  farther than the second half's own 90th-percentile nearest-neighbour distance. The steps
  before it are the transient, states the expert passes once and never revisits.

For a gait (Hopper) a useful ``N`` is the transient's length; for a reaching task the transient
*is* the task (the way to the goal), so dropping it would drop what is to be imitated.

Usage::

    python benchmarks/demonstration_transient.py --out benchmarks/results/demonstration_transient.md
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.envs import POINT_REACH_ID, make_env
from torchrl_ndi.experts import available_experts, expert_demonstrations

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import report_header  # noqa: E402


def reset_states(env_id: str, resets: int, seed: int) -> torch.Tensor:
    """``resets`` initial observations of ``env_id`` (one env, seeded once, reset again and again)."""
    env = make_env(env_id, seed=seed)
    states = torch.stack([env.reset()["observation"] for _ in range(resets)])
    env.close()
    return states


def reset_exit(observation: torch.Tensor, resets: torch.Tensor, z: float) -> int:
    """First step farther than ``z`` reset standard deviations from the reset mean in some coordinate
    (a coordinate the reset never varies counts as left once it moves by more than 1e-6)."""
    scale = resets.std(0).clamp_min(1e-6 / z)
    outside = ((observation - resets.mean(0)).abs() / scale > z).any(-1)
    return int(outside.float().argmax()) if outside.any() else observation.shape[0]


def recurrence_start(observation: torch.Tensor, lag: int) -> int:
    """First step whose state recurs in the second half (see the module docstring)."""
    scaled = observation / observation.std(0).clamp_min(1e-6)
    half = scaled.shape[0] // 2
    second = scaled[half:]
    time = torch.arange(scaled.shape[0])
    dist = torch.cdist(scaled, second)
    dist[(time[:, None] - time[None, half:]).abs() < lag] = float("inf")
    nearest = dist.min(1).values
    threshold = nearest[half:].quantile(0.9)
    recurs = nearest <= threshold
    return int(recurs.float().argmax())


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", default=",".join([POINT_REACH_ID, *available_experts()]))
    p.add_argument("--resets", type=int, default=500)
    p.add_argument("--reset-z", type=float, default=5.0)
    p.add_argument("--lag", type=int, default=10, help="recurrence: neighbours at least this many steps apart")
    p.add_argument("--seed", type=int, default=0, help="which demonstration (expert_demonstrations' seed)")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    _, _, lines = report_header("How long is a demonstration's way out of the reset state?",
                                "demonstration_transient.py", threads=1)
    lines += [
        "",
        f"One demonstration per task (`expert_demonstrations(env, num_trajectories=1, seed={args.seed})`). "
        f"Reset exit: first step more than {args.reset_z:g} reset stds from the mean of {args.resets} resets. "
        f"Recurrence: first step whose state recurs in the demonstration's second half (lag >= {args.lag}). "
        "Hopper-v5's rows with 50 steps skipped are the `skip-50` runs of `ndi_hopper`.",
        "",
        "| task | steps | reset exit | recurrence (transient) | transient / steps |",
        "|---|---|---|---|---|",
    ]
    for env_id in args.envs.split(","):
        demo = expert_demonstrations(env_id, num_trajectories=1, seed=args.seed)
        obs = demo["observation"]
        exit_step = reset_exit(obs, reset_states(env_id, args.resets, seed=args.seed), args.reset_z)
        transient = recurrence_start(obs, args.lag)
        lines.append(f"| {env_id} | {obs.shape[0]} | {exit_step} | {transient} | {transient / obs.shape[0]:.2f} |")
    atomic_write_text("\n".join(lines) + "\n", args.out)
    sys.stdout.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
