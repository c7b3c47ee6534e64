"""Where the time of one NDI-SAC env step goes: the loop's phases, then the update's ops.

    python benchmarks/sac_step_profile.py --env Hopper-v5 --variant ndi --steps 1000 --repeats 3

Builds the loop of ``sac_throughput.py``'s ``--variant`` (the same env, networks, batch, reward
transforms and collector), runs ``--warmup`` random steps, then times ``--repeats`` blocks of
``--steps`` env steps each, phase by phase:

* ``collect``: the collector producing a batch (policy, env step, TorchRL bookkeeping);
* ``extend``: writing the batch into the replay buffer (with the NDI variants that cache
  ``log q``, the density is evaluated here, once per transition);
* ``sample``: drawing a batch of 256 (with the NDI variants, the MI reward is computed here);
* ``update``: one :class:`~torchrl_ndi.training.SACUpdater` step;
* ``weights``: ``collector.update_policy_weights_()``.

Each phase is reported in milliseconds per env step (the median over repeats). Then
``torch.profiler`` records ``--profile-updates`` updates on one sampled batch and the script
lists the update's aten ops by self CPU time, grouped (matmuls, dtype casts, optimiser,
everything else) and one by one, with the number of op calls per update: the update's cost is
mostly how many small ops it dispatches, not its FLOPs. Writes a markdown report with the
command, machine, date and commit.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import ROOT, VARIANTS, build_torchrl_loop, report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402

PHASES = ("collect", "extend", "sample", "update", "weights")
MATMULS = {"aten::mm", "aten::addmm", "aten::bmm", "aten::baddbmm", "aten::linear", "aten::matmul"}
CASTS = {"aten::copy_", "aten::_to_copy"}


def _group(name: str) -> str:
    if name in MATMULS:
        return "matmuls"
    if name in CASTS:
        return "dtype casts and copies"
    if "adam" in name.lower() or name.startswith("Optimizer."):
        return "optimiser"
    return "other ops (elementwise, reductions, views, autograd)"


def _time_phases(args, *, block_steps: int) -> tuple[list[dict[str, float]], object, object]:
    collector, rb, sac, schedule = build_torchrl_loop(args, args.variant)
    blocks: list[dict[str, float]] = []
    current: dict[str, float] = defaultdict(float)
    frames, timed = 0, 0
    iterator = iter(collector)
    while True:
        t0 = time.perf_counter()
        try:
            data = next(iterator)
        except StopIteration:
            break
        t1 = time.perf_counter()
        rb.extend(data.reshape(-1))
        t2 = time.perf_counter()
        frames += data.numel()
        sample_s = update_s = 0.0
        for _ in range(schedule.updates(frames=frames, new_frames=data.numel())):
            a = time.perf_counter()
            batch = rb.sample()
            b = time.perf_counter()
            sac.step(batch)
            c = time.perf_counter()
            sample_s += b - a
            update_s += c - b
        t3 = time.perf_counter()
        collector.update_policy_weights_()
        t4 = time.perf_counter()
        if frames <= args.warmup:
            continue
        for name, seconds in zip(PHASES, (t1 - t0, t2 - t1, sample_s, update_s, t4 - t3)):
            current[name] += seconds
        timed += data.numel()
        if timed >= block_steps:
            blocks.append({name: current[name] / timed * 1e3 for name in PHASES})
            current, timed = defaultdict(float), 0
    collector.shutdown()
    return blocks, rb, sac


def _profile_update(rb, sac, updates: int) -> tuple[list[tuple[str, float, int]], float]:
    from torch.profiler import ProfilerActivity, profile

    batch = rb.sample()
    for _ in range(20):
        sac.step(batch)
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(updates):
            sac.step(batch)
    rows = [(e.key, e.self_cpu_time_total / updates / 1e3, e.count // updates) for e in prof.key_averages()
            if e.self_cpu_time_total > 0]
    total = sum(ms for _, ms, _ in rows)
    return sorted(rows, key=lambda r: -r[1]), total


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--variant", default="ndi", choices=sorted(VARIANTS))
    p.add_argument("--steps", type=int, default=1000, help="timed env steps per repeat")
    p.add_argument("--warmup", type=int, default=1000, help="untimed random steps before learning")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--frames-per-batch", type=int, default=50)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--profile-updates", type=int, default=100)
    p.add_argument("--top", type=int, default=15, help="ops listed one by one")
    p.add_argument("--out", help="report path (default: benchmarks/results/sac_step_profile_<variant>.md)")
    args = p.parse_args()
    if args.steps % args.frames_per_batch:
        p.error("--steps must be a multiple of --frames-per-batch")
    # the loop runs every block in one go: its buffer and collector are sized for all of them
    loop_args = argparse.Namespace(**{**vars(args), "steps": args.steps * args.repeats})
    blocks, rb, sac = _time_phases(loop_args, block_steps=args.steps)
    rows, update_ms = _profile_update(rb, sac, args.profile_updates)

    med = {name: statistics.median(b[name] for b in blocks) for name in PHASES}
    step_ms = statistics.median(sum(b.values()) for b in blocks)
    groups: dict[str, list[float]] = defaultdict(lambda: [0.0, 0])
    for name, ms, calls in rows:
        groups[_group(name)][0] += ms
        groups[_group(name)][1] += calls
    _, _, header = report_header(f"Where an env step of the `{args.variant}` loop goes ({args.env})",
                                 "sac_step_profile.py", args.threads)
    lines = [
        *header,
        f"- variant `{args.variant}` of `benchmarks/sac_throughput.py` (SAC loss, matmul dtype, optimiser layout,"
        f" lean collection policy, NDI reward, density cached): {', '.join(str(x) for x in VARIANTS[args.variant])}",
        f"- {args.repeats} blocks of {args.steps} env steps after {args.warmup} random ones; one update of"
        f" batch 256 per env step; collector batches of {args.frames_per_batch} frames",
        "",
        "## Phases, ms per env step (median over blocks)",
        "",
        "| phase | ms per env step | share | blocks |",
        "|---|---|---|---|",
        *[f"| {name} | {med[name]:.2f} | {med[name] / step_ms:.0%} | "
          f"{', '.join(f'{b[name]:.2f}' for b in blocks)} |" for name in PHASES],
        f"| total | {step_ms:.2f} | | {', '.join(f'{sum(b.values()):.2f}' for b in blocks)} |",
        "",
        f"That is {1e3 / step_ms:.1f} env steps/s under the timer (the timer itself costs a few microseconds"
        " per phase).",
        "",
        f"## The update's ops ({args.profile_updates} profiled updates on one batch)",
        "",
        f"Self CPU time of all ops: {update_ms:.2f} ms per update (the profiler adds its own cost per op, so"
        " this is above the timed update; the shares are what to read).",
        "",
        "| group | ms per update | share | op calls per update |",
        "|---|---|---|---|",
        *[f"| {g} | {ms:.2f} | {ms / update_ms:.0%} | {calls} |"
          for g, (ms, calls) in sorted(groups.items(), key=lambda kv: -kv[1][0])],
        "",
        "| op | ms per update | share | calls per update |",
        "|---|---|---|---|",
        *[f"| `{name}` | {ms:.3f} | {ms / update_ms:.1%} | {calls} |" for name, ms, calls in rows[: args.top]],
    ]
    out = Path(args.out or ROOT / "benchmarks" / "results" / f"sac_step_profile_{args.variant}.md")
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text("\n".join(lines) + "\n", out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
