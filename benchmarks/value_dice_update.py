"""ValueDICE updates per second with nu's matmuls in float32 and in bfloat16 (no env, same batches), interleaved.

    python benchmarks/value_dice_update.py --repeats 5

One update is the example's: ``ValueDICELoss`` on a replay batch and an expert batch of 256
(nu and the actor on five and three batches of states, the gradient penalty's double
backward), one backward of the summed losses, both Adam steps. The two variants share the
initial weights and the batches and run back to back in each repeat, so slow drift of a
shared machine cancels in the per-repeat ratios. Writes
``benchmarks/results/value_dice_update.md``.
"""
from __future__ import annotations

import argparse
import datetime as dt
import statistics
import subprocess
import time
from pathlib import Path

import torch
from tensordict import TensorDict
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_ndi.agents import Standardizer, StateActionMLP, make_sac_actor
from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.envs import make_env
from torchrl_ndi.objectives import ValueDICELoss
from torchrl_ndi.training import ValueDICEUpdater

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = ("float32", "bfloat16")
WARMUP = 20
DEFAULT_OUT = str(ROOT / "benchmarks" / "results" / "value_dice_update.md")


def _updates_per_second(dtype: str, batches: list[TensorDict], obs_spec, act_spec, states: torch.Tensor) -> float:
    torch.manual_seed(0)
    actor = make_sac_actor(obs_spec, act_spec, observation_standardizer=Standardizer.from_data(states))
    nu = StateActionMLP(obs_spec.shape[-1], act_spec.shape[-1], output_bias=False, matmul_dtype=dtype)
    update = ValueDICEUpdater(ValueDICELoss(nu, actor)).step

    for batch in batches[:WARMUP]:  # warm-up (oneDNN builds its kernels on first use), not timed
        update(batch)
    start = time.perf_counter()
    for batch in batches[WARMUP:]:
        update(batch)
    return (len(batches) - WARMUP) / (time.perf_counter() - start)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--updates", type=int, default=60)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--out", default=DEFAULT_OUT)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    env = make_env(args.env, seed=0)
    obs_spec, act_spec = env.observation_spec["observation"], env.action_spec
    data = env.rollout(3000, break_when_any_done=False).reshape(-1)
    keys = ["observation", "action", ("next", "observation"), ("next", "terminated")]
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(data.numel()), batch_size=256)
    rb.extend(data.select(*keys))
    batches = []
    for _ in range(args.updates + WARMUP):
        batch = rb.sample()
        batch["expert"] = rb.sample()
        batches.append(batch)
    results = {v: [] for v in VARIANTS}
    for _ in range(args.repeats):
        for v in VARIANTS:
            results[v].append(_updates_per_second(v, batches, obs_spec, act_spec, data["observation"]))
    med = {v: statistics.median(r) for v, r in results.items()}
    ratio = statistics.median(b / f for f, b in zip(results["float32"], results["bfloat16"]))
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=ROOT).stdout.strip()
    lines = [
        f"# ValueDICE updates per second by nu's matmul dtype ({args.env} sizes, batch 256 + 256, 256 x 256)",
        "",
        f"- command: `python benchmarks/value_dice_update.py --repeats {args.repeats} --updates {args.updates} "
        f"--threads {args.threads}{'' if args.out == DEFAULT_OUT else ' --out ' + args.out}`",
        f"- {args.threads} torch threads, torch {torch.__version__}, "
        f"bfloat16 natively supported: {torch.ops.mkldnn._is_mkldnn_bf16_supported()}; date "
        f"{dt.datetime.now(dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}; commit {commit}",
        "- the actor runs in float32 in both rows; nu's output layer is float32 in both",
        "",
        "| nu matmuls | median updates/s | runs |",
        "|---|---|---|",
    ]
    for v in VARIANTS:
        lines.append(f"| {v} | {med[v]:.1f} | {', '.join(f'{x:.1f}' for x in results[v])} |")
    lines += ["", f"Median per-repeat ratio bfloat16 / float32: {ratio:.2f}"]
    atomic_write_text("\n".join(lines) + "\n", args.out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
