"""Aggregate SAC throughput of K seeds: lock-step in one process against one process per seed (ours and SB3).

    python benchmarks/lockstep_throughput.py --env Hopper-v5 --steps 1000 --repeats 3

Every arrangement trains seeds ``0 .. K-1`` with the same settings (256 x 256 networks, batch
256, one update per env step per seed, ``--warmup`` uniform-random steps per seed first, not
timed) and is timed over the next ``--steps`` env steps *per seed*; its row is the aggregate,
env steps of all its seeds per second. Arrangements:

* ``lockstep-K<k>-t<threads>`` (and ``lockstep-x2-K<k>-t1``: two such processes side by side, one
  thread each, ``2k`` seeds in all): the loop of ``examples/ndi_sac_lockstep.py`` (``--loop ndi``,
  the default: each seed's own NDI reward) or ``examples/train_expert_lockstep.py``
  (``--loop sac``), issue 20: ``k`` seeds stacked in one process with ``threads`` torch threads;
* ``ours-x2-t1``: two single runs of the same default loop side by side, one thread each (the
  ``ndi-default`` or ``sac-default`` row of ``sac_throughput.py``); ``ours-x1-t2``: one such
  run with two threads;
* ``sb3-x2-t1``, ``sb3-x1-t2``: the same two arrangements of Stable-Baselines3's SAC (on the env
  reward: SB3 has no NDI; as in ``sac_throughput.py``).

Arrangements run one at a time, in an order rotated between repeats (interleaved); the report
gives the median aggregate and, per repeat, the ratio to the best SB3 arrangement of that repeat.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import ROOT, report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402


def _worker_lockstep(args) -> float:
    import torch
    from omegaconf import OmegaConf
    from torchrl.collectors import Collector

    from torchrl_ndi.data import interleave_seeds, make_lockstep_replay_buffer
    from torchrl_ndi.envs import make_env, make_lockstep_env
    from torchrl_ndi.training import LockstepSACAgent, UpdateSchedule

    torch.set_num_threads(args.threads)
    sac = OmegaConf.load(ROOT / "examples" / "config" / "sac" / "continuous.yaml")
    sac.matmul_dtype = args.matmul_dtype
    seeds = list(range(args.seeds))
    k = len(seeds)
    agent = LockstepSACAgent.from_config(make_env(args.env), sac, seeds=seeds)
    transform = None
    if args.loop == "ndi":  # each seed's own NDI reward, as in ndi_sac_lockstep.py
        from sac_throughput import benchmark_ndi_reward

        from torchrl_ndi.transforms import PerSeedTransform

        transform = PerSeedTransform([benchmark_ndi_reward(make_env(args.env, seed=seed)) for seed in seeds])
    rb = make_lockstep_replay_buffer(num_seeds=k, capacity=args.warmup + args.steps, batch_size=256,
                                     generators=agent.sampling_generators, transform=transform)
    total = args.warmup + args.steps
    collector = Collector(make_lockstep_env(args.env, seeds=seeds), agent.policy,
                          frames_per_batch=k * args.frames_per_batch, total_frames=k * total,
                          auto_register_policy_transforms=False)
    schedule = UpdateSchedule(utd_ratio=1.0, init_random_frames=args.warmup)
    agent.policy.uniform = True
    frames, start = 0, None
    for data in collector:
        rb.extend(interleave_seeds(data, k))
        frames += data.shape[1]
        if start is None and frames >= args.warmup:
            start, start_frames = time.perf_counter(), frames
        for _ in range(schedule.updates(frames=frames, new_frames=data.shape[1])):
            agent.updater.step(rb.sample().reshape(k, -1))
        agent.policy.uniform = frames < args.warmup
    collector.shutdown()
    return k * (frames - start_frames) / (time.perf_counter() - start)


def _worker(args) -> float:
    if args.worker == "lockstep":
        return _worker_lockstep(args)
    import sac_throughput

    one = argparse.Namespace(env=args.env, seed=args.seed, threads=args.threads, warmup=args.warmup, steps=args.steps,
                             frames_per_batch=args.frames_per_batch)
    if args.worker == "sb3":
        return sac_throughput._worker_sb3(one)
    return sac_throughput._worker_torchrl(one, "ndi-default" if args.loop == "ndi" else "sac-default")


def _arrangements(lockstep_seeds: list[int], lockstep_threads: list[int]) -> dict[str, tuple[str, int, int, int]]:
    """``name -> (worker, processes side by side, seeds per process, threads per process)``."""
    out = {f"lockstep-K{k}-t{t}": ("lockstep", 1, k, t) for t in lockstep_threads for k in lockstep_seeds}
    # two lock-step processes side by side, one thread each (the arrangement the single runs prefer)
    out.update({f"lockstep-x2-K{k}-t1": ("lockstep", 2, k, 1) for k in lockstep_seeds})
    for impl in ("ours", "sb3"):
        out[f"{impl}-x2-t1"] = (impl, 2, 1, 1)
        out[f"{impl}-x1-t2"] = (impl, 1, 1, 2)
    return out


def _measure(args, worker: str, processes: int, seeds: int, threads: int) -> float:
    procs = []
    for p in range(processes):
        cmd = [sys.executable, __file__, "--worker", worker, "--env", args.env, "--steps", str(args.steps),
               "--warmup", str(args.warmup), "--frames-per-batch", str(args.frames_per_batch),
               "--threads", str(threads), "--seeds", str(seeds), "--seed", str(p),
               "--matmul-dtype", args.matmul_dtype, "--loop", args.loop]
        procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT))
    total = 0.0
    for proc in procs:
        out, err = proc.communicate()
        if proc.returncode != 0:
            raise RuntimeError(f"{worker} failed:\n{err[-3000:]}")
        total += json.loads(out.strip().splitlines()[-1])["fps"]
    return total


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--steps", type=int, default=1000, help="timed env steps per seed")
    p.add_argument("--warmup", type=int, default=1000, help="untimed random steps per seed before learning")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--frames-per-batch", type=int, default=50, help="collector frames per seed between updates")
    p.add_argument("--lockstep-seeds", default="3,5,8")
    p.add_argument("--lockstep-threads", default="2")
    p.add_argument("--loop", choices=["ndi", "sac"], default="ndi",
                   help="ndi: the default NDI loop (each seed's own reward); sac: plain SAC on the env reward")
    p.add_argument("--matmul-dtype", default="float32", help="the lock-step rows' matmul dtype (float32, bfloat16)")
    p.add_argument("--arrangements", default="", help="comma-separated subset of the rows (default: all)")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "lockstep_throughput"))
    p.add_argument("--worker", choices=["lockstep", "ours", "sb3"], help=argparse.SUPPRESS)
    p.add_argument("--threads", type=int, default=1, help=argparse.SUPPRESS)
    p.add_argument("--seeds", type=int, default=1, help=argparse.SUPPRESS)
    p.add_argument("--seed", type=int, default=0, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker:
        print(json.dumps({"fps": _worker(args)}))
        return

    table = _arrangements([int(k) for k in args.lockstep_seeds.split(",")],
                          [int(t) for t in args.lockstep_threads.split(",")])
    names = [n for n in args.arrangements.split(",") if n] or list(table)
    unknown = sorted(set(names) - set(table))
    if unknown:
        raise SystemExit(f"unknown arrangements {unknown}; choose from {sorted(table)}")
    runs = []
    for r in range(args.repeats):
        order = names[r % len(names):] + names[: r % len(names)]
        for name in order:
            fps = _measure(args, *table[name])
            runs.append({"arrangement": name, "repeat": r, "fps": fps})
            print(f"repeat {r} {name}: {fps:.1f} aggregate env steps/s", file=sys.stderr)

    by = {(x["repeat"], x["arrangement"]): x["fps"] for x in runs}
    sb3 = [n for n in names if n.startswith("sb3")]
    command, commit, header = report_header(f"Lock-step seeds: aggregate SAC throughput on {args.env}",
                                            "lockstep_throughput.py", max(t for *_, t in table.values()))
    lines = [
        *header,
        f"- {args.steps} timed env steps per seed after {args.warmup} uniform-random ones, one update per env step "
        f"per seed, batch 256, 256 x 256 networks, "
        + ("the default NDI loop (MADE reward cached at write time, MI term at sample time; SB3: SAC on the env "
           "reward)" if args.loop == "ndi" else "plain SAC on the env reward")
        + f" (default settings; lock-step rows with {args.matmul_dtype} matmuls); collectors of {args.frames_per_batch} frames per seed; "
        f"{args.repeats} interleaved repeats",
        "- aggregate: env steps of all the arrangement's seeds per second (processes side by side: their sum)",
        "",
        "| arrangement | processes x seeds x threads | median aggregate env steps/s | runs | ratio to best SB3 |",
        "|---|---|---|---|---|",
    ]
    for name in names:
        _, procs, seeds, threads = table[name]
        fps = [by[(r, name)] for r in range(args.repeats)]
        ratio = (f"{statistics.median(by[(r, name)] / max(by[(r, s)] for s in sb3) for r in range(args.repeats)):.2f}"
                 if sb3 else "n/a")
        lines.append(f"| {name} | {procs} x {seeds} x {threads} | {statistics.median(fps):.1f} | "
                     f"{', '.join(f'{x:.1f}' for x in fps)} | {ratio} |")
    out = Path(args.out)
    atomic_write_text("\n".join(lines) + "\n", out.with_suffix(".md"))
    atomic_write_text(json.dumps({"command": command, "commit": commit, "runs": runs}, indent=1), out.with_suffix(".json"))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
