"""How close one SAC update comes to this core's matmul rate: ours (single run, lock-step) against SB3.

    python benchmarks/update_flops.py --env Hopper-v5 --seeds 1 5 8 --repeats 5

Issue 20 asks lock-step seeds to reach twice SB3's aggregate throughput. Stacking seeds can only
remove per-op overhead; it cannot remove arithmetic. This script measures how much of an update is
arithmetic. For each learner it builds the update of the env's SAC (256 x 256 networks, batch 256,
twin Q-networks, Adam, the settings of ``examples/config/sac/continuous.yaml``) on a replay buffer
of random transitions and reports:

* FLOPs per seed-update, counted with ``torch.utils.flop_counter``'s per-op formulas over one update
  (forward and backward matmuls; Adam's element-wise work is not counted, and is small);
* milliseconds per seed-update, the median over ``--repeats`` interleaved blocks of ``--updates``;
* the achieved rate (FLOPs / time) and its fraction of ``peak``: the median rate of a lone
  ``baddbmm`` of the update's largest shape (``[2, 2B, 256] x [2, 256, 256]``, the twin Q hidden
  layer on a batch of ``2B`` rows), in the same dtype and thread count;
* ``bound``: the most any arrangement of the same FLOPs could gain over SB3's update, if it ran
  at the peak rate: SB3's time per update over (the learner's FLOPs / peak).

Learners: ``sb3`` (Stable-Baselines3's ``SAC.train(gradient_steps=1)``), ``ours`` (the project's
``SACUpdater`` on :class:`~torchrl_ndi.objectives.FusedSACLoss`, float32) and
``lockstep-K<k>`` (:class:`~torchrl_ndi.objectives.LockstepSACLoss` of ``k`` seeds), each also
with ``--matmul-dtype bfloat16`` when asked. Run on quiet cores; the report gives the command,
machine, date and commit.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import ROOT, report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402

BATCH = 256


def _sb3_update(env_id: str, seed: int):
    """SB3's SAC with a buffer of random transitions; returns a callable doing one gradient step."""
    import gymnasium as gym
    import numpy as np
    from stable_baselines3 import SAC

    import torchrl_ndi.envs  # noqa: F401  (registers the package's tasks with Gymnasium)

    env = gym.make(env_id)
    model = SAC("MlpPolicy", env, batch_size=BATCH, buffer_size=10_000, policy_kwargs={"net_arch": [256, 256]},
                seed=seed, device="cpu")
    rng = np.random.default_rng(seed)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    for _ in range(2 * BATCH):
        model.replay_buffer.add(rng.normal(size=(1, obs_dim)), rng.normal(size=(1, obs_dim)),
                                rng.uniform(-1, 1, size=(1, act_dim)), rng.normal(size=(1,)),
                                np.zeros(1, dtype=bool), [{}])
    model._setup_learn(total_timesteps=1)  # the logger train() writes to
    return lambda: model.train(gradient_steps=1, batch_size=BATCH)


def _ours_update(env_id: str, seeds: int | None, matmul_dtype: str):
    """Our SACUpdater on FusedSACLoss (``seeds=None``) or LockstepSACLoss of ``seeds`` seeds, on a random batch."""
    import torch
    from omegaconf import OmegaConf
    from tensordict import TensorDict

    from torchrl_ndi.envs import make_env
    from torchrl_ndi.training import LockstepSACAgent, SACAgent

    sac = OmegaConf.load(ROOT / "examples" / "config" / "sac" / "continuous.yaml")
    sac.matmul_dtype = matmul_dtype
    env = make_env(env_id)
    obs_dim = env.observation_spec["observation"].shape[-1]
    act_dim = env.action_spec.shape[-1]
    lead = [] if seeds is None else [seeds]
    agent = (SACAgent.from_config(env, sac) if seeds is None
             else LockstepSACAgent.from_config(env, sac, seeds=list(range(seeds))))
    gen = torch.Generator().manual_seed(0)
    batch = TensorDict({
        "observation": torch.randn(*lead, BATCH, obs_dim, generator=gen),
        "action": torch.rand(*lead, BATCH, act_dim, generator=gen) * 2 - 1,
        "next": {"observation": torch.randn(*lead, BATCH, obs_dim, generator=gen),
                 "reward": torch.randn(*lead, BATCH, 1, generator=gen),
                 "done": torch.zeros(*lead, BATCH, 1, dtype=torch.bool),
                 "terminated": torch.zeros(*lead, BATCH, 1, dtype=torch.bool)},
    }, batch_size=[*lead, BATCH])
    return lambda: agent.updater.step(batch.clone(False))


def _flops(update) -> int:
    """FLOPs of one ``update()``, by torch's own per-op formulas (``torch.utils.flop_counter``).

    A dispatch mode rather than ``FlopCounterMode``, whose module tracker cannot walk tensordict modules.
    """
    from torch.utils._python_dispatch import TorchDispatchMode
    from torch.utils.flop_counter import flop_registry

    class Count(TorchDispatchMode):
        total = 0

        def __torch_dispatch__(self, func, types, args=(), kwargs=None):
            kwargs = kwargs or {}
            out = func(*args, **kwargs)
            formula = flop_registry.get(func._overloadpacket)
            if formula is not None:
                Count.total += formula(*args, **kwargs, out_val=out)
            return out

    update()  # lazy state (Adam moments) first
    with Count():
        update()
    return Count.total


def _peak_rate(dtype: str, repeats: int) -> float:
    """FLOP/s of a lone baddbmm of the update's largest shape, in ``dtype``: the median over ``repeats``."""
    import torch

    dt = getattr(torch, dtype)
    h, w, b = torch.randn(2, 2 * BATCH, 256, dtype=dt), torch.randn(2, 256, 256, dtype=dt), torch.randn(2, 1, 256, dtype=dt)
    flops = 2 * 2 * (2 * BATCH) * 256 * 256
    rates = []
    for _ in range(repeats):
        for _ in range(5):
            torch.baddbmm(b, h, w)
        start = time.perf_counter()
        for _ in range(50):
            torch.baddbmm(b, h, w)
        rates.append(50 * flops / (time.perf_counter() - start))
    return statistics.median(rates)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="Hopper-v5")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 5, 8],
                        help="lock-step seed counts; 1 is the single-run FusedSACLoss")
    parser.add_argument("--matmul-dtype", nargs="+", default=["float32"], choices=["float32", "bfloat16"])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--updates", type=int, default=30, help="updates per timed block")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--note", default="", help="a line on the machine's load, written into the report")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "update_flops.md")
    args = parser.parse_args()

    import torch

    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    learners: dict[str, tuple] = {}  # name -> (update, seeds per update, dtype)
    try:
        learners["sb3"] = (_sb3_update(args.env, 0), 1, "float32")
    except ImportError:
        print("stable-baselines3 is not installed: the sb3 row and the bound are left out", file=sys.stderr)
    for dtype in args.matmul_dtype:
        for k in args.seeds:
            name = ("ours" if k == 1 else f"lockstep-K{k}") + ("" if dtype == "float32" else f"-{dtype}")
            learners[name] = (_ours_update(args.env, None if k == 1 else k, dtype), k, dtype)
    flops = {name: _flops(update) / k for name, (update, k, _) in learners.items()}
    times: dict[str, list[float]] = {name: [] for name in learners}
    names = list(learners)
    for repeat in range(args.repeats):  # interleaved, the order rotated between repeats
        for name in names[repeat % len(names):] + names[:repeat % len(names)]:
            update, k, _ = learners[name]
            for _ in range(3):
                update()
            start = time.perf_counter()
            for _ in range(args.updates):
                update()
            times[name].append((time.perf_counter() - start) / args.updates / k)
    peaks = {dtype: _peak_rate(dtype, args.repeats) for dtype in {d for _, _, d in learners.values()}}

    command, _, lines = report_header(f"One SAC update against this core's matmul rate, {args.env}", "update_flops.py",
                                      args.threads)
    med = {name: statistics.median(t) for name, t in times.items()}
    lines += [
        f"- batch {BATCH}, 256 x 256 networks, twin Q, one Adam step; {args.repeats} interleaved repeats of "
        f"{args.updates} updates; FLOPs counted by torch.utils.flop_counter's formulas (matmuls, forward and backward)",
        "- peak: a lone baddbmm [2, 512, 256] x [2, 256, 256] (the twin Q hidden layer), "
        + ", ".join(f"{d} {p / 1e9:.1f} GFLOP/s" for d, p in sorted(peaks.items())),
        "- bound: SB3's time per update / (the row's FLOPs per seed-update / peak): the most any arrangement "
        "of the row's arithmetic could gain over SB3's update at the peak rate",
        *([f"- load: {args.note}"] if args.note else []),
        "",
        "| learner | MFLOP per seed-update | ms per seed-update (median) | runs | GFLOP/s | fraction of peak | "
        "speed-up over SB3 | bound |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, (_, _, dtype) in learners.items():
        rate = flops[name] / med[name]
        speedup = f"{med['sb3'] / med[name]:.2f}" if "sb3" in med else "-"
        bound = f"{med['sb3'] / (flops[name] / peaks[dtype]):.2f}" if "sb3" in med else "-"
        lines.append(f"| {name} | {flops[name] / 1e6:.0f} | {med[name] * 1e3:.2f} | "
                     f"{', '.join(f'{t * 1e3:.2f}' for t in times[name])} | {rate / 1e9:.1f} | "
                     f"{rate / peaks[dtype]:.2f} | {speedup} | {bound} |")
    atomic_write_text("\n".join(lines) + "\n", args.out)
    print("\n".join(lines))
    print(f"wrote {args.out} ({command})", file=sys.stderr)


if __name__ == "__main__":
    main()
