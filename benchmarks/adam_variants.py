"""SAC updates per second with torch's Adam implementations (no env, same batches), interleaved.

    python benchmarks/adam_variants.py --repeats 6

Writes benchmarks/results/adam_variants.md with the medians and ratios.
"""
from __future__ import annotations

import argparse
import datetime as dt
import statistics
import subprocess
import time
from pathlib import Path

import torch
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
from torchrl_ndi.envs import make_env
from torchrl_ndi.training import SACUpdater

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--repeats", type=int, default=6)
    p.add_argument("--updates", type=int, default=130)
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    env = make_env(args.env, seed=0)
    obs_spec, act_spec = env.observation_spec["observation"], env.action_spec
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(5000), batch_size=256)
    rb.extend(env.rollout(2000, break_when_any_done=False).reshape(-1))
    kinds = ["for-loop", "foreach", "fused"]
    results = {k: [] for k in kinds}
    for _ in range(args.repeats):
        for kind in kinds:
            torch.manual_seed(0)
            loss, target = make_sac_loss(make_sac_actor(obs_spec, act_spec), make_sac_qvalue(obs_spec, act_spec),
                                         action_spec=act_spec)
            sac = SACUpdater(loss, target, adam_implementation=kind)
            batches = [rb.sample() for _ in range(args.updates + 20)]
            for b in batches[:20]:  # warm-up, not timed
                sac.step(b)
            start = time.perf_counter()
            for b in batches[20:]:
                sac.step(b)
            results[kind].append(args.updates / (time.perf_counter() - start))
    med = {k: statistics.median(v) for k, v in results.items()}
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    lines = [
        f"# SAC updates per second by Adam implementation ({args.env} sizes, batch 256, 256 x 256)",
        "",
        f"- command: `python benchmarks/adam_variants.py --repeats {args.repeats} --updates {args.updates}`",
        f"- {args.threads} torch threads, torch {torch.__version__}; date "
        f"{dt.datetime.now(dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}; commit {commit}",
        "",
        "| Adam | median updates/s | runs | ratio to for-loop |",
        "|---|---|---|---|",
    ]
    for k in kinds:
        lines.append(f"| {k} | {med[k]:.1f} | {', '.join(f'{x:.1f}' for x in results[k])} | {med[k] / med['for-loop']:.2f} |")
    out = ROOT / "benchmarks" / "results" / "adam_variants.md"
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
