"""TorchRL's own speed tools for SAC against the library's fast path, update by update (issue 18).

    python benchmarks/torchrl_speed_tools.py --updates 300 --repeats 3

TorchRL's SAC script (``sota-implementations/sac/sac.py``) speeds its update with two tools:
:func:`torchrl.objectives.group_optimizers` (the three Adam optimisers as one, stepped once
after one backward pass of the summed losses) and :func:`torchrl._utils.compile_with_warmup`
(``torch.compile`` of the whole update after a first eager call). This script times SAC updates
on a fixed batch of Hopper-v5-sized data (11-D states, 3-D actions, batch 256, 256 x 256
networks, one thread by default) for:

- ``torchrl``: TorchRL's ``SACLoss`` with three Adam optimisers (``SACUpdater`` with
  ``optimizer_layout="separate"``; one backward of the summed losses, as TorchRL's script does);
- ``torchrl+group``: the same loss with ``group_optimizers`` of the three;
- ``torchrl+group+compile``: that update wrapped in ``compile_with_warmup`` (inductor);
- ``fused``: the library's default, ``FusedSACLoss`` (float32) with one Adam of three groups;
- ``fused+compile``: the default update wrapped in ``compile_with_warmup``.

Every variant runs in its own process, variants in rotated order per repeat. Each process
builds its networks from the same seed, runs ``--warmup`` updates untimed (the compiled
variants compile there; the compile time is reported), then times ``--blocks`` blocks of
``--updates`` updates and reports the median block's updates per second. Ratios to
``torchrl`` are taken per repeat and then the median.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from sac_throughput import report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402

VARIANTS = ("torchrl", "torchrl+group", "torchrl+group+compile", "fused", "fused+compile")
OBS_DIM, ACT_DIM, BATCH = 11, 3, 256


def _batch(seed: int):
    import torch
    from tensordict import TensorDict

    g = torch.Generator().manual_seed(seed)
    n = BATCH
    return TensorDict({
        "observation": torch.randn(n, OBS_DIM, generator=g),
        "action": torch.rand(n, ACT_DIM, generator=g) * 2 - 1,
        "next": TensorDict({
            "observation": torch.randn(n, OBS_DIM, generator=g),
            "reward": torch.randn(n, 1, generator=g),
            "done": torch.zeros(n, 1, dtype=torch.bool),
            "terminated": torch.zeros(n, 1, dtype=torch.bool),
        }, batch_size=[n]),
    }, batch_size=[n])


def build_update(variant: str, seed: int):
    """``update(batch) -> loss sum`` for ``variant`` (one SAC update per call)."""
    import torch
    from torchrl._utils import compile_with_warmup
    from torchrl.data import Bounded, Unbounded
    from torchrl.objectives import group_optimizers

    from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
    from torchrl_ndi.training import SACUpdater

    torch.manual_seed(seed)
    obs_spec = Unbounded(shape=(OBS_DIM,))
    act_spec = Bounded(low=-1.0, high=1.0, shape=(ACT_DIM,))
    implementation = "fused" if variant.startswith("fused") else "torchrl"
    loss, target = make_sac_loss(make_sac_actor(obs_spec, act_spec), make_sac_qvalue(obs_spec, act_spec),
                                 action_spec=act_spec, implementation=implementation, matmul_dtype="float32")
    if variant == "torchrl":
        return SACUpdater(loss, target, optimizer_layout="separate").step
    if variant.startswith("fused"):
        step = SACUpdater(loss, target, optimizer_layout="joint").step
        return compile_with_warmup(step, warmup=1) if variant.endswith("+compile") else step
    # TorchRL's script: three Adams grouped into one, one backward of the summed losses
    adam = {"fused": True}
    optimizer = group_optimizers(
        torch.optim.Adam(list(loss.actor_network_params.flatten_keys().values()), lr=3e-4, **adam),
        torch.optim.Adam(list(loss.qvalue_network_params.flatten_keys().values()), lr=3e-4, **adam),
        torch.optim.Adam([loss.log_alpha], lr=3e-4, **adam),
    )

    def update(batch):
        out = loss(batch)
        total = out["loss_actor"] + out["loss_qvalue"] + out["loss_alpha"]
        total.backward()
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)
        target.step()
        return total.detach()

    return compile_with_warmup(update, warmup=1) if variant.endswith("+compile") else update


def worker(args: argparse.Namespace) -> dict:
    import torch

    torch.set_num_threads(args.threads)
    update = build_update(args.worker, args.seed)
    batch = _batch(args.seed)
    start = time.perf_counter()
    for _ in range(args.warmup):
        update(batch.clone())
    warmup_s = time.perf_counter() - start
    rates = []
    for _ in range(args.blocks):
        start = time.perf_counter()
        for _ in range(args.updates):
            update(batch.clone())
        rates.append(args.updates / (time.perf_counter() - start))
    return {"variant": args.worker, "updates_per_s": statistics.median(rates), "warmup_s": warmup_s}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--updates", type=int, default=300, help="updates per timed block")
    p.add_argument("--blocks", type=int, default=3)
    p.add_argument("--warmup", type=int, default=20, help="untimed updates first (compilation happens here)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--variants", default=",".join(VARIANTS))
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "torchrl_speed_tools.md"))
    p.add_argument("--worker", choices=VARIANTS, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.worker:
        print(json.dumps(worker(args)))
        return
    variants = [v for v in args.variants.split(",") if v]
    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown:
        raise SystemExit(f"--variants: unknown {unknown}; known: {list(VARIANTS)}")
    runs = []
    for r in range(args.repeats):
        for variant in variants[r % len(variants):] + variants[: r % len(variants)]:
            cmd = [sys.executable, __file__, "--worker", variant, "--updates", str(args.updates), "--blocks",
                   str(args.blocks), "--warmup", str(args.warmup), "--threads", str(args.threads), "--seed",
                   str(args.seed)]
            out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
            if out.returncode != 0:
                raise RuntimeError(f"{variant} failed:\n{out.stderr[-3000:]}")
            result = {**json.loads(out.stdout.strip().splitlines()[-1]), "repeat": r}
            runs.append(result)
            print(f"repeat {r} {variant}: {result['updates_per_s']:.1f} updates/s "
                  f"(warm-up {result['warmup_s']:.1f} s)", file=sys.stderr, flush=True)

    by = {(x["repeat"], x["variant"]): x for x in runs}
    _, _, header = report_header("TorchRL's SAC speed tools against the fast path", "torchrl_speed_tools.py",
                                 args.threads)
    lines = [
        *header,
        f"- SAC updates on one fixed batch of {BATCH} Hopper-v5-sized rows ({OBS_DIM}-D states, {ACT_DIM}-D actions),"
        f" 256 x 256 networks, float32; {args.warmup} untimed updates, then the median of {args.blocks} blocks of"
        f" {args.updates}; {args.repeats} repeats in rotated order, each variant in its own process",
        "",
        "| variant | median updates/s | runs | ratio to torchrl | warm-up (s, incl. compilation) |",
        "|---|---|---|---|---|",
    ]
    for v in variants:
        rates = [by[(r, v)]["updates_per_s"] for r in range(args.repeats)]
        ratio = (f"{statistics.median(by[(r, v)]['updates_per_s'] / by[(r, 'torchrl')]['updates_per_s'] for r in range(args.repeats)):.2f}"
                 if "torchrl" in variants else "n/a")
        warm = statistics.median(by[(r, v)]["warmup_s"] for r in range(args.repeats))
        lines.append(f"| {v} | {statistics.median(rates):.1f} | {', '.join(f'{x:.1f}' for x in rates)} | {ratio} "
                     f"| {warm:.1f} |")
    atomic_write_text("\n".join(lines) + "\n", Path(args.out))
    atomic_write_text(json.dumps(runs, indent=1) + "\n", Path(args.out).with_suffix(".json"))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
