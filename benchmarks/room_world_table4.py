"""Table 4 of Kim et al. (NeurIPS 2021): rooms visited in Room World, policy entropy only vs the SAELBO.

    python benchmarks/room_world_table4.py --out runs/sweeps/room_world --parallel 2

Runs ``examples/room_world.py`` for every ``lambda_f`` and seed through the sweep runner (finished
runs are skipped, so an interrupted table resumes), adds the uniform-random policy and the
scripted expert over the same number of episodes, and writes ``benchmarks/results/room_world_table4.md``
with the command, machine, date and commit.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

import gymnasium as gym
import numpy as np

import torchrl_ndi.envs  # noqa: F401  (registers Room World)
from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.envs import ROOM_WORLD_ID, room_world_expert_actions
from torchrl_ndi.sweeps import SweepSpec, run_sweep

PAPER = {"random": "1.3 ± 0.3", 1.0: "1.5 ± 0.6", 0.1: "3.2 ± 0.9", 0.01: "6.7 ± 2.5", 0.0: "1.4 ± 0.4",
         "expert": "10 ± 0"}


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def scripted_rooms(policy, episodes: int, seed: int) -> list[int]:
    env, rng = gym.make(ROOM_WORLD_ID), np.random.default_rng(seed)
    out = []
    for _ in range(episodes):
        env.reset(seed=int(rng.integers(2**31)))
        truncated, t, info = False, 0, {}
        while not truncated:
            *_, truncated, info = env.step(policy(t, rng))
            t += 1
        out.append(info["rooms_visited"])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="runs/sweeps/room_world")
    parser.add_argument("--lambdas", type=float, nargs="+", default=[0.0, 0.01, 0.1, 1.0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--frames", type=int, default=20000)
    parser.add_argument("--bandwidth", type=float, default=None, help="critic bandwidth (default: the config's)")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--parallel", type=int, default=1)
    parser.add_argument("--results", default="benchmarks/results/room_world_table4.md")
    args = parser.parse_args()

    overrides = {"sac.total_frames": args.frames, "eval.episodes": args.episodes, "progress": False, "threads": 1}
    if args.bandwidth is not None:
        overrides["reward.bandwidth"] = args.bandwidth
    spec = SweepSpec(name="room_world_table4", methods=["room_world"], envs=[ROOM_WORLD_ID], seeds=args.seeds,
                     grid={"reward.lambda_f": args.lambdas}, overrides=overrides)
    outcomes = run_sweep(spec, args.out, parallel=args.parallel)
    failed = [o.run_id for o in outcomes if o.status == "failed"]
    if failed:
        sys.exit(f"runs failed: {failed}; see failed.json in their folders")

    rows = []
    for lam in args.lambdas:
        per_seed = []
        for run in spec.runs():
            if run.settings["reward.lambda_f"] == lam:
                per_seed.append(json.loads((Path(args.out) / run.run_id / "results.json").read_text())["rooms_visited_mean"])
        label = f"lambda_f = {lam:g}" + (" (policy entropy only)" if lam == 0 else " (SAELBO)")
        rows.append((label, np.mean(per_seed), np.std(per_seed), ", ".join(f"{v:.2f}" for v in per_seed),
                     PAPER.get(lam, "")))
    n = args.episodes * len(args.seeds)
    rand = scripted_rooms(lambda t, rng: int(rng.integers(4)), n, seed=0)
    expert_actions = room_world_expert_actions()
    expert = scripted_rooms(lambda t, rng: expert_actions[t] if t < len(expert_actions) else 0, n, seed=0)
    rows = [("random (uniform)", np.mean(rand), np.std(rand), f"{n} episodes", PAPER["random"]), *rows,
            ("expert (scripted, visits every room)", np.mean(expert), np.std(expert), f"{n} episodes",
             PAPER["expert"])]

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    lines = [
        "# Room World, Table 4: rooms visited in 100 steps",
        "",
        f"Command: `python {' '.join(sys.argv)}`  ",
        f"Machine: {_cpu_name()}, {os.cpu_count()} CPUs, {platform.system()} {platform.machine()}, "
        f"Python {platform.python_version()}; "
        f"date {datetime.now(timezone.utc):%Y-%m-%d}; commit {commit or 'unknown'}.",
        "",
        f"Learners: discrete SAC (TorchRL `DiscreteSACLoss`, temperature fixed at 1), {args.frames} env steps, "
        f"seeds {args.seeds}; each seed's score is the mean over {args.episodes} episodes of the stochastic policy. "
        "Rows of the learners are mean ± std over seeds; random and expert rows are mean ± std over "
        f"{n} episodes. Rooms count the ten side rooms, not the start room (the paper's random row, 1.3, "
        "suggests it counts the start room too; its expert row, 10, suggests not).",
        "",
        "| agent | rooms visited (ours) | per seed / episodes | paper |",
        "|---|---|---|---|",
    ]
    for label, mean, std, detail, paper in rows:
        lines.append(f"| {label} | {mean:.2f} ± {std:.2f} | {detail} | {paper} |")
    atomic_write_text("\n".join(lines) + "\n", Path(args.results))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
