"""What the MI reward costs per sampled batch, by where its marginals come from, and the occupancy entropy.

    python benchmarks/mi_reward_cost.py --out benchmarks/results/mi_reward_cost.md

One ``MIReward`` (fixed Gaussian-kernel critic, Hopper-v5's 11-D states, batch 256) per way of
drawing the marginals, timed interleaved: ``batch`` (leave-one-out over the batch), ``recent``
(the default: a fresh 256-transition subset of the last 1000 written) and ``recent, whole
window`` (``marginal_samples=1000``, every transition of the window). Beside them, the other terms
a batch may pay for: ``OccupancyEntropyReward`` (``reward.occupancy_entropy > 0``: 5-nearest-neighbour
distances of the batch's next states among the last 1000 written) and, for scale, the density
reward itself uncached (MADE 2 x 256 on Hopper-v5's 11 + 3 dimensions, ``reward.cache_density=false``;
cached, the default, it is paid once per transition written), and one update of the default SAC
(fused loss, float32, 2 x 256 networks, joint Adam: what every sampled batch pays). Medians over
repeats of 200 batches each; ratios to ``batch`` and to the SAC update measured in the same run.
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
from torchrl_ndi.density import MADE  # noqa: E402
from torchrl_ndi.transforms import DensityReward, GaussianKernelCritic, MIReward, OccupancyEntropyReward  # noqa: E402

STATE_DIM, ACTION_DIM, BATCH, WINDOW = 11, 3, 256, 1000


def _transitions(n: int) -> TensorDict:
    return TensorDict(observation=torch.randn(n, STATE_DIM),
                      action=torch.rand(n, ACTION_DIM) * 2 - 1,
                      next=TensorDict(observation=torch.randn(n, STATE_DIM), reward=torch.zeros(n, 1), batch_size=[n]),
                      batch_size=[n])


SAC_ROW = "one SAC update (fused, float32, for scale)"


def _sac_update():
    """The default SAC's updater on Hopper-v5's dimensions and a batch of 256 for it."""
    from torchrl.data import Bounded, Unbounded

    from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
    from torchrl_ndi.training import SACUpdater

    obs_spec, act_spec = Unbounded(STATE_DIM), Bounded(-1.0, 1.0, shape=(ACTION_DIM,))
    actor = make_sac_actor(obs_spec, act_spec)
    loss, target = make_sac_loss(actor, make_sac_qvalue(obs_spec, act_spec), action_spec=act_spec,
                                 implementation="fused", matmul_dtype="float32")
    batch = _transitions(BATCH)
    batch["next", "done"] = batch["next", "terminated"] = torch.zeros(BATCH, 1, dtype=torch.bool)
    return SACUpdater(loss, target, optimizer_layout="joint"), batch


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
                "recent, whole window": MIReward(critic, marginal_samples=WINDOW),
                "occupancy entropy (k 5, last 1000 states)": OccupancyEntropyReward(STATE_DIM, memory_size=WINDOW),
                "density reward, uncached (MADE 2 x 256)": DensityReward(MADE(STATE_DIM, ACTION_DIM).eval())}
    variants["occupancy entropy (k 5, last 1000 states)"].fit_expert(torch.randn(WINDOW, STATE_DIM))
    written = _transitions(WINDOW)
    for t in variants.values():
        t.inv(written.clone())  # what ReplayBuffer.extend does: fills the recent-transition window
    batch = _transitions(BATCH)
    sac, sac_batch = _sac_update()
    variants[SAC_ROW] = lambda _: sac.step(sac_batch)
    times = {name: [] for name in variants}
    for _ in range(args.repeats):
        for name, t in variants.items():
            start = time.perf_counter()
            for _ in range(args.calls):
                t(batch.clone())
            times[name].append((time.perf_counter() - start) / args.calls * 1e3)
    base, update = statistics.median(times["batch"]), statistics.median(times[SAC_ROW])
    _, _, lines = report_header("MI reward cost per batch by marginals, and the occupancy entropy's (issue 15)", "mi_reward_cost.py", args.threads)
    lines += ["", f"Batch {BATCH}, {STATE_DIM}-D states, window {WINDOW}; median of {args.repeats} interleaved "
              f"repeats of {args.calls} batches.", "", "| term (MI rows: its marginals) | ms per batch | ratio to batch | ratio to a SAC update |",
              "|---|---|---|---|"]
    lines += [f"| {name} | {statistics.median(v):.3f} | {statistics.median(v) / base:.2f} | "
              f"{statistics.median(v) / update:.2f} |" for name, v in times.items()]
    atomic_write_text("\n".join(lines) + "\n", args.out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
