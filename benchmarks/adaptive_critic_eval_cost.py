"""What scoring one evaluation's episodes with the adaptive MI critic costs, by how many transitions it is fitted on.

    python benchmarks/adaptive_critic_eval_cost.py --out benchmarks/results/adaptive_critic_eval_cost.md

An evaluation scores its episodes together under the imitation reward, each part that is scored against
the policy's occupancy taking those episodes as their own marginals (``MIReward.own_marginals``). With
``reward.critic=adaptive`` that refits the critic's bandwidth and offset on the scored batch: 15 candidate
bandwidths over every pair, so its cost grows with the square of the transitions. Timed interleaved on
Hopper-v5's 11-D states, 5 episodes of 1000 steps (5000 transitions): the critic fitted on at most
``marginal_samples`` (256, drawn uniformly: the library's behaviour) against all of them (``marginal_samples``
of 5000, the behaviour before), and the default fixed kernel for scale. Medians over repeats, ratios to the
fixed kernel measured in the same run; the rewards' means are given so that the fit's difference shows.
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
from torchrl_ndi.transforms import AdaptiveKernelCritic, GaussianKernelCritic, MIReward  # noqa: E402

STATE_DIM, STEPS = 11, 5000


def _episodes(generator: torch.Generator) -> TensorDict:
    """A predictable walk in 11-D, standing for 5 evaluation episodes of 1000 steps."""
    states = torch.cumsum(0.1 * torch.randn(STEPS + 1, STATE_DIM, generator=generator), 0)
    return TensorDict(observation=states[:-1], next=TensorDict(observation=states[1:], reward=torch.zeros(STEPS, 1),
                                                               batch_size=[STEPS]), batch_size=[STEPS])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "adaptive_critic_eval_cost.md"))
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    batch = _episodes(torch.Generator().manual_seed(0))
    terms = {"adaptive, fitted on 256 of them (drawn uniformly)": MIReward(AdaptiveKernelCritic(STATE_DIM), lambda_f=1.0),
             "adaptive, fitted on all 5000": MIReward(AdaptiveKernelCritic(STATE_DIM), lambda_f=1.0,
                                                      marginal_samples=STEPS),
             "fixed kernel (default critic)": MIReward(GaussianKernelCritic(STATE_DIM), lambda_f=1.0)}
    times: dict[str, list[float]] = {name: [] for name in terms}
    means: dict[str, float] = {}
    for _ in range(args.repeats):
        for name, term in terms.items():  # interleaved: the machine's load falls on every row alike
            with term.own_marginals():
                start = time.perf_counter()
                r = term(batch.clone())["next", "reward"]
                times[name].append(time.perf_counter() - start)
            means[name] = float(r.mean())
    fixed = statistics.median(times["fixed kernel (default critic)"])
    rows = [f"| {name} | {statistics.median(t):.2f} | {statistics.median(t) / fixed:.0f} | {means[name]:.3f} |"
            for name, t in times.items()]
    _, _, header = report_header("Scoring an evaluation's episodes with the adaptive MI critic (issue 15)",
                                 Path(__file__).name, args.threads)
    text = "\n".join([
        *header, "",
        f"{STEPS} transitions of 11-D states scored as their own marginals; median of {args.repeats} interleaved "
        "repeats.", "",
        "| critic | seconds per evaluation | ratio to the fixed kernel | mean r_f |", "|---|---|---|---|",
        *rows, ""])
    atomic_write_text(text, args.out)
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
