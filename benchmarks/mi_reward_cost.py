"""What the MI reward costs per sampled batch, by where its marginals come from.

    python benchmarks/mi_reward_cost.py --out benchmarks/results/mi_reward_cost.md

One ``MIReward`` (fixed Gaussian-kernel critic, Hopper-v5's 11-D states, batch 256) per way of
drawing the marginals, timed interleaved: ``batch`` (leave-one-out over the batch), ``recent``
(the default: a fresh 256-transition subset of the last 1000 written) and ``recent, whole
window`` (``marginal_samples=1000``, every transition of the window). Medians over repeats of
200 batches each; ratios to ``batch`` measured in the same run.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import torch
from tensordict import TensorDict

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import ROOT, report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402
from torchrl_ndi.transforms import GaussianKernelCritic, MIReward  # noqa: E402

STATE_DIM, BATCH, WINDOW = 11, 256, 1000


def _transitions(n: int) -> TensorDict:
    return TensorDict(observation=torch.randn(n, STATE_DIM),
                      next=TensorDict(observation=torch.randn(n, STATE_DIM), reward=torch.zeros(n, 1), batch_size=[n]),
                      batch_size=[n])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--calls", type=int, default=200)
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "mi_reward_cost.md"))
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    critic = GaussianKernelCritic(STATE_DIM)
    variants = {"batch": MIReward(critic, marginals="batch"),
                "recent": MIReward(critic),
                "recent, whole window": MIReward(critic, marginal_samples=WINDOW)}
    written = _transitions(WINDOW)
    for t in variants.values():
        t.inv(written.clone())  # what ReplayBuffer.extend does: fills the recent-transition window
    batch = _transitions(BATCH)
    times = {name: [] for name in variants}
    for _ in range(args.repeats):
        for name, t in variants.items():
            start = time.perf_counter()
            for _ in range(args.calls):
                t(batch.clone())
            times[name].append((time.perf_counter() - start) / args.calls * 1e3)
    base = statistics.median(times["batch"])
    _, _, lines = report_header("MI reward cost per batch by marginals (issue 15)", "mi_reward_cost.py", args.threads)
    lines += ["", f"Batch {BATCH}, {STATE_DIM}-D states, window {WINDOW}; median of {args.repeats} interleaved "
              f"repeats of {args.calls} batches.", "", "| marginals | ms per batch | ratio to batch |", "|---|---|---|"]
    lines += [f"| {name} | {statistics.median(v):.3f} | {statistics.median(v) / base:.2f} |" for name, v in times.items()]
    atomic_write_text("\n".join(lines) + "\n", args.out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
