"""SAC training throughput: Stable-Baselines3 vs a plain TorchRL SAC loop vs NDI-SAC, side by side.

    python benchmarks/sac_throughput.py --env Hopper-v5 --steps 2000 --repeats 3

Each (method, repeat) runs in its own process, in an interleaved order, with the same
settings: 256 x 256 networks, batch 256, one gradient update per env step, ``--warmup``
random steps first (not timed). Only the steps after the warm-up are timed. The parent
writes a markdown table of medians and ratios (with the command, machine, date and commit)
and the raw runs as JSON. ``stable-baselines3`` is an optional benchmark dependency; its rows
are skipped when it is not installed.
"""
from __future__ import annotations

import argparse
import datetime as dt
import json
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Each TorchRL variant: (SAC loss implementation, matmul dtype, optimiser layout, lean collection policy,
# NDI reward transforms, density reward cached at write time). The ndi-* rows add one change at a
# time, from the loop as it was before the speed work (ndi-reference) to the default (ndi).
VARIANTS = {
    "torchrl": ("torchrl", None, "separate", False, False, False),
    "sac-fast": ("fused", "bfloat16", "joint", True, False, False),
    "ndi-reference": ("torchrl", None, "separate", False, True, False),
    "ndi+cache": ("torchrl", None, "separate", False, True, True),
    "ndi+fused": ("fused", "float32", "separate", False, True, True),
    "ndi+bf16": ("fused", "bfloat16", "separate", False, True, True),
    "ndi+joint": ("fused", "bfloat16", "joint", False, True, True),
    "ndi": ("fused", "bfloat16", "joint", True, True, True),
    # the defaults since issue 15 (``sac.matmul_dtype=float32``): float32 matmuls, which also avoids
    # bfloat16's slow path on CPUs without native bfloat16 (AVX2 only: 60x slower matmuls)
    "sac-default": ("fused", "float32", "joint", True, False, False),
    "ndi-default": ("fused", "float32", "joint", True, True, True),
}
METHODS = ("sb3", *VARIANTS)


def _worker_sb3(args) -> float:
    import gymnasium as gym
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    import torchrl_ndi.envs  # noqa: F401  (registers the package's tasks with Gymnasium)

    torch.set_num_threads(args.threads)

    class Clock(BaseCallback):
        def __init__(self):
            super().__init__()
            self.start = None

        def _on_step(self) -> bool:
            if self.num_timesteps == args.warmup and self.start is None:
                self.start = time.perf_counter()
            return True

    model = SAC("MlpPolicy", gym.make(args.env), learning_starts=args.warmup, batch_size=256, train_freq=1,
                gradient_steps=1, buffer_size=args.warmup + args.steps, policy_kwargs={"net_arch": [256, 256]},
                seed=args.seed, device="cpu")
    clock = Clock()
    model.learn(total_timesteps=args.warmup + args.steps, callback=clock)
    return args.steps / (time.perf_counter() - clock.start)


def benchmark_ndi_reward(env, *, cache: bool = True):
    """The NDI reward transform of the throughput rows: MADE and the fixed MI critic, fitted briefly on
    a random policy's pairs (the reward's cost does not depend on how well q fits)."""
    from torchrl_ndi.density import MADE
    from torchrl_ndi.objectives import DensityNLLLoss
    from torchrl_ndi.training import fit_density
    from torchrl_ndi.transforms import GaussianKernelCritic, density_reward_floor, ndi_reward

    demos = env.rollout(1000, break_when_any_done=False).reshape(-1)
    obs_dim, act_dim = demos["observation"].shape[-1], demos["action"].shape[-1]
    density = MADE(obs_dim, act_dim)
    fit_density(DensityNLLLoss(density), demos, epochs=1, progress=False)
    critic = GaussianKernelCritic(obs_dim)
    critic.fit_standardization(demos["observation"])
    return ndi_reward(density, critic, lambda_f=0.005, cache_density_reward=cache,
                      reward_floor=density_reward_floor(density, demos, margin=20.0))


def build_torchrl_loop(args, variant: str):
    """The pieces of one TorchRL variant's loop on ``args.env``: ``(collector, replay buffer, SACUpdater, schedule)``.

    ``args`` needs ``env``, ``seed``, ``threads``, ``warmup``, ``steps`` and ``frames_per_batch``.
    """
    import torch
    from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

    from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
    from torchrl_ndi.envs import make_env
    from torchrl_ndi.training import SACUpdater, UpdateSchedule, make_collector

    implementation, matmul_dtype, layout, lean_policy, with_ndi, cache = VARIANTS[variant]
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    env = make_env(args.env, seed=args.seed)
    obs_spec, act_spec = env.observation_spec["observation"], env.action_spec
    transform = benchmark_ndi_reward(env, cache=cache) if with_ndi else None
    actor = make_sac_actor(obs_spec, act_spec)
    loss, target = make_sac_loss(actor, make_sac_qvalue(obs_spec, act_spec), action_spec=act_spec,
                                 implementation=implementation, matmul_dtype=matmul_dtype)
    sac = SACUpdater(loss, target, optimizer_layout=layout)
    rb = TensorDictReplayBuffer(storage=LazyTensorStorage(args.warmup + args.steps), batch_size=256,
                                transform=transform)
    schedule = UpdateSchedule(utd_ratio=1.0, init_random_frames=args.warmup)
    collector = make_collector(env, actor, frames_done=0, total_frames=args.warmup + args.steps,
                               frames_per_batch=args.frames_per_batch, init_random_frames=args.warmup, device="cpu",
                               lean_policy=lean_policy)
    return collector, rb, sac, schedule


def _worker_torchrl(args, variant: str) -> float:
    collector, rb, sac, schedule = build_torchrl_loop(args, variant)
    frames, start = 0, None
    for data in collector:
        rb.extend(data.reshape(-1))
        frames += data.numel()
        if start is None and frames >= args.warmup:
            start, start_frames = time.perf_counter(), frames
        for _ in range(schedule.updates(frames=frames, new_frames=data.numel())):
            sac.step(rb.sample())
        collector.update_policy_weights_()
    collector.shutdown()
    return (frames - start_frames) / (time.perf_counter() - start)


def _run_worker(args) -> None:
    if args.worker == "sb3":
        fps = _worker_sb3(args)
    else:
        fps = _worker_torchrl(args, args.worker)
    print(json.dumps({"method": args.worker, "fps": fps}))


def _machine() -> str:
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import os

    return f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, Python {platform.python_version()}"


def report_header(title: str, script: str, threads: int) -> tuple[str, str, list[str]]:
    """``(command, commit, lines)``: a report's title and its command, machine, date and commit lines."""
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT).stdout.strip()
    command = f"python benchmarks/{script} " + " ".join(sys.argv[1:])
    return command, commit, [
        f"# {title}",
        "",
        f"- command: `{command}`",
        f"- machine: {_machine()}, {threads} torch threads",
        f"- date: {dt.datetime.now(dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}; commit: {commit}",
    ]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--steps", type=int, default=2000, help="timed env steps per run")
    p.add_argument("--warmup", type=int, default=1000, help="untimed random steps before learning")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--frames-per-batch", type=int, default=50,
                   help="TorchRL collector batch (updates per batch = this, so 1 update per env step)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--methods", default=",".join(METHODS))
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sac_throughput"))
    p.add_argument("--worker", choices=METHODS, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker:
        _run_worker(args)
        return

    methods = [m for m in args.methods.split(",") if m]
    if "sb3" in methods:
        try:
            import stable_baselines3  # noqa: F401
        except ImportError:
            print("stable-baselines3 is not installed: skipping its rows", file=sys.stderr)
            methods.remove("sb3")
    runs = []
    for r in range(args.repeats):
        order = methods[r % len(methods):] + methods[: r % len(methods)]  # rotate: interleaved
        for method in order:
            cmd = [sys.executable, __file__, "--worker", method, "--env", args.env, "--steps", str(args.steps),
                   "--warmup", str(args.warmup), "--threads", str(args.threads), "--seed", str(args.seed),
                   "--frames-per-batch", str(args.frames_per_batch)]
            out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
            if out.returncode != 0:
                raise RuntimeError(f"{method} failed:\n{out.stderr[-3000:]}")
            result = json.loads(out.stdout.strip().splitlines()[-1])
            result["repeat"] = r
            runs.append(result)
            print(f"repeat {r} {method}: {result['fps']:.1f} env steps/s", file=sys.stderr)

    med = {m: statistics.median(x["fps"] for x in runs if x["method"] == m) for m in methods}
    command, commit, header = report_header(f"SAC throughput on {args.env}", "sac_throughput.py", args.threads)
    lines = [
        *header,
        f"- {args.steps} timed env steps per run after {args.warmup} random ones, one update per env step, "
        f"batch 256, 256 x 256 networks; TorchRL collector batches of {args.frames_per_batch} frames;"
        f" {args.repeats} interleaved repeats, each in its own process",
        "",
        "Variants (SAC loss, matmul dtype, optimiser layout, lean collection policy, NDI reward, density"
        " reward cached at write time):",
        "",
        *[f"- `{m}`: {', '.join(str(x) for x in VARIANTS[m])}" for m in methods if m in VARIANTS],
        "",
        "Ratios are medians of the per-repeat ratios (each repeat runs every method back to back), so slow"
        " drift of the shared machine cancels.",
        "",
        "| method | median env steps/s | runs | ratio to SB3 | ratio to plain TorchRL | ratio to sac-fast |",
        "|---|---|---|---|---|---|",
    ]

    def ratio(m: str, ref: str) -> str:
        if ref not in methods:
            return "n/a"
        by_repeat = {(x["repeat"], x["method"]): x["fps"] for x in runs}
        return f"{statistics.median(by_repeat[(r, m)] / by_repeat[(r, ref)] for r in range(args.repeats)):.2f}"

    for m in methods:
        fps = [f"{x['fps']:.1f}" for x in runs if x["method"] == m]
        lines.append(f"| {m} | {med[m]:.1f} | {', '.join(fps)} | {ratio(m, 'sb3')} | {ratio(m, 'torchrl')} "
                     f"| {ratio(m, 'sac-fast')} |")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    out.with_suffix(".json").write_text(json.dumps({"command": command, "commit": commit, "runs": runs}, indent=1))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
