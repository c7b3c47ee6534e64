"""How fast this CPU multiplies in float32 and in bfloat16, and what ``matmul_dtype="auto"`` picks here.

    python benchmarks/matmul_dtype_speed.py --out benchmarks/results/matmul_dtype_speed.md

Times a SAC-sized matmul (a batch of 256 rows through a 256 x 256 layer) in float32 and in
bfloat16, on 1 thread, as the median of ``--blocks`` blocks of ``--calls`` calls after a warm-up.
CPUs differ here by far more than any other part of the library: with native bfloat16
(AVX-512 BF16 or AMX) a bfloat16 matmul is faster than float32, without it oneDNN falls back to
a slow path. :func:`torchrl_ndi.nn.default_matmul_dtype` reads oneDNN's answer, so ``"auto"``
never picks the slow path; the table says what it picked on the machine that wrote it.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from sac_throughput import report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402
from torchrl_ndi.nn import default_matmul_dtype  # noqa: E402


def time_matmul(dtype: torch.dtype, *, calls: int, blocks: int, size: int = 256) -> float:
    """Median milliseconds of one ``(size, size) @ (size, size)`` matmul in ``dtype``."""
    a = torch.randn(size, size).to(dtype)
    b = torch.randn(size, size).to(dtype)
    for _ in range(3):
        a @ b
    per_call = []
    for _ in range(blocks):
        start = time.perf_counter()
        for _ in range(calls):
            a @ b
        per_call.append((time.perf_counter() - start) / calls * 1e3)
    return statistics.median(per_call)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--calls", type=int, default=50)
    p.add_argument("--blocks", type=int, default=5)
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "matmul_dtype_speed.md"))
    args = p.parse_args()
    torch.set_num_threads(1)
    load = os.getloadavg()[0]
    ms = {name: time_matmul(dtype, calls=args.calls, blocks=args.blocks)
          for name, dtype in (("float32", torch.float32), ("bfloat16", torch.bfloat16))}
    _, _, lines = report_header("Matmul speed by dtype on this CPU", "matmul_dtype_speed.py", 1)
    lines += [
        f"- CPU capability (torch): {torch.backends.cpu.get_cpu_capability()}; oneDNN native bfloat16:"
        f" {torch.ops.mkldnn._is_mkldnn_bf16_supported()}; `matmul_dtype=\"auto\"` picks"
        f" {str(default_matmul_dtype('cpu')).replace('torch.', '')}",
        f"- 256 x 256 by 256 x 256, median of {args.blocks} blocks of {args.calls} calls; load average at the"
        f" start {load:.1f} (other processes on the {os.cpu_count()} cores)",
        "",
        "| dtype | ms per matmul | relative to float32 |",
        "|---|---|---|",
        *[f"| {name} | {value:.3f} | {value / ms['float32']:.2f} |" for name, value in ms.items()],
    ]
    atomic_write_text("\n".join(lines) + "\n", Path(args.out))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
