"""Throughput on a shared CPU: one SAC run alone, beside one and beside two busy processes (issue 16).

    python benchmarks/contention.py --env Hopper-v5 --steps 800 --repeats 3

Each measurement is one :mod:`sac_throughput` worker (its own process: ``--steps`` timed env
steps after ``--warmup`` random ones, one update per env step, batch 256, 256 x 256 networks),
started while ``N`` busy processes (pure-Python spin loops, one core each) run beside it. The
settings compared (``--settings``, ``method:threads[:passive]``):

- ``threads`` ``all``: torch's default (one per core, what ``threads: 0`` gives), else that many;
- ``passive``: ``OMP_WAIT_POLICY=PASSIVE`` in the worker's environment (OpenMP threads sleep
  at a barrier instead of spinning, so a descheduled thread does not stall the others as long).

Every repeat runs each (setting, load) once, loads in rotated order and settings in rotated
order within a load, so slow drift of the machine spreads over all cells. The table gives
medians over repeats, each setting's median relative to its own speed alone, and the ratio to
SB3 at the same load with the same threads, taken per repeat and then the median.

A measurement that has not finished after ``--timeout`` seconds is stopped and counts as at most
``(warm-up + steps) / timeout`` env steps/s (shown as ``<x``; a median over such bounds is a
bound too). Each measurement is saved to ``<out>.json`` as it finishes; re-running the same
command skips the measurements already there (same env, steps, warm-up and seed), so an
interrupted benchmark resumes.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from sac_throughput import METHODS, report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402

SPIN = "while True: pass"


def parse_setting(text: str) -> tuple[str, str, bool]:
    """``"ndi-default:1:passive"`` to ``("ndi-default", "1", True)``; threads are a count or ``all``."""
    parts = text.split(":")
    if len(parts) not in (2, 3) or parts[0] not in METHODS or not (parts[1] == "all" or parts[1].isdigit()):
        raise SystemExit(f"--settings: {text!r} is not method:threads[:passive] with a method of {METHODS} "
                         "and threads a count or 'all'")
    if len(parts) == 3 and parts[2] != "passive":
        raise SystemExit(f"--settings: the third field of {text!r} can only be 'passive'")
    return parts[0], parts[1], len(parts) == 3


def measure(args: argparse.Namespace, setting: str, busy: int) -> tuple[float, bool]:
    """``(env steps/s, finished)`` of one worker for ``setting`` while ``busy`` spin loops run.

    A worker stopped at ``args.timeout`` gives ``(upper bound, False)``.
    """
    method, threads, passive = parse_setting(setting)
    env = dict(os.environ)
    env.pop("OMP_NUM_THREADS", None)
    if passive:
        env["OMP_WAIT_POLICY"] = "PASSIVE"
    count = str(os.cpu_count() if threads == "all" else threads)
    spinners = [subprocess.Popen([sys.executable, "-c", SPIN]) for _ in range(busy)]
    try:
        out = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "sac_throughput.py"), "--worker", method,
                              "--env", args.env, "--steps", str(args.steps), "--warmup", str(args.warmup),
                              "--threads", count, "--seed", str(args.seed)],
                             capture_output=True, text=True, cwd=ROOT, env=env, timeout=args.timeout)
    except subprocess.TimeoutExpired:
        return (args.warmup + args.steps) / args.timeout, False
    finally:
        for spinner in spinners:
            spinner.terminate()
            spinner.wait()
    if out.returncode != 0:
        raise RuntimeError(f"{setting} beside {busy} busy failed:\n{out.stderr[-3000:]}")
    return float(json.loads(out.stdout.strip().splitlines()[-1])["fps"]), True


def sb3_twin(setting: str) -> str:
    """The SB3 setting with the same threads as ``setting`` (SB3 itself has no wait-policy variant here)."""
    _, threads, _ = parse_setting(setting)
    return f"sb3:{threads}"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--steps", type=int, default=800, help="timed env steps per measurement")
    p.add_argument("--warmup", type=int, default=1000, help="untimed random steps before learning")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--busy", default="0,1,2", help="numbers of busy processes beside the run")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--settings", default="ndi-default:all,ndi-default:1,ndi-default:all:passive,sb3:all,sb3:1")
    p.add_argument("--timeout", type=float, default=300.0, help="seconds before a measurement is stopped")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "contention.md"))
    args = p.parse_args()
    settings = [s for s in args.settings.split(",") if s]
    for setting in settings:
        parse_setting(setting)
    loads = [int(b) for b in args.busy.split(",")]

    partial = Path(args.out).with_suffix(".json")
    protocol = {"env": args.env, "steps": args.steps, "warmup": args.warmup, "seed": args.seed}
    saved = json.loads(partial.read_text()) if partial.exists() else {}
    done = saved.get("measurements", {}) if saved.get("protocol") == protocol else {}
    fps: dict[tuple[str, int, int], float] = {}
    finished: dict[tuple[str, int, int], bool] = {}
    for r in range(args.repeats):
        for i in range(len(loads)):
            busy = loads[(i + r) % len(loads)]
            order = settings[r % len(settings):] + settings[: r % len(settings)]
            for setting in order:
                key = f"{setting}|{busy}|{r}"
                if key in done:
                    value, complete = done[key]["fps"], done[key]["finished"]
                else:
                    value, complete = measure(args, setting, busy)
                    done[key] = {"fps": value, "finished": complete}
                    atomic_write_text(json.dumps({"protocol": protocol, "measurements": done}, indent=1) + "\n",
                                      partial)
                fps[(setting, busy, r)], finished[(setting, busy, r)] = value, complete
                print(f"repeat {r}, {busy} busy, {setting}: {'' if complete else '<'}{value:.1f} env steps/s",
                      file=sys.stderr, flush=True)

    def med(setting: str, busy: int) -> float:
        return statistics.median(fps[(setting, busy, r)] for r in range(args.repeats))

    def bound(setting: str, busy: int) -> str:
        """``"<"`` where a stopped measurement is at or above the median (so the median is a bound)."""
        m = med(setting, busy)
        return "<" if any(not finished[(setting, busy, r)] and fps[(setting, busy, r)] >= m
                          for r in range(args.repeats)) else ""

    def shown(key: tuple[str, int, int]) -> str:
        return f"{'' if finished[key] else '<'}{fps[key]:.1f}"

    def ratio(setting: str, other: str, busy: int) -> str:
        if other not in settings or other == setting:
            return "n/a"
        if not all(finished[(s, busy, r)] for s in (setting, other) for r in range(args.repeats)):
            return "n/a (a run stopped)"
        return f"{statistics.median(fps[(setting, busy, r)] / fps[(other, busy, r)] for r in range(args.repeats)):.2f}"

    _, _, header = report_header(f"SAC throughput on a shared CPU ({args.env})", "contention.py", 0)
    header[3] = header[3].replace(", 0 torch threads", "; threads per setting below")
    lines = [
        *header,
        f"- {args.steps} timed env steps per measurement after {args.warmup} random ones; {args.repeats} repeats;"
        " a busy process is a pure-Python spin loop (one core); `<x`: stopped after"
        f" {args.timeout:g} s, at most x env steps/s",
        "- settings: `method:threads[:passive]`; `all` = torch's default, one thread per core"
        f" ({os.cpu_count()} here); `passive` = `OMP_WAIT_POLICY=PASSIVE`",
        "- `ndi-default`: the default NDI loop (`examples/ndi_sac.py`'s SAC settings: fused loss, float32"
        " matmuls, one Adam, lean collection policy, MADE reward cached at write time, MI term);"
        " `sb3`: Stable-Baselines3's SAC with the same settings",
        "",
        "| setting | busy | median env steps/s | runs | of its speed alone | ratio to SB3 (same threads, same load) |",
        "|---|---|---|---|---|---|",
    ]
    for setting in settings:
        for busy in loads:
            runs = ", ".join(shown((setting, busy, r)) for r in range(args.repeats))
            alone = f"{bound(setting, busy)}{med(setting, busy) / med(setting, 0):.2f}" if 0 in loads else "n/a"
            lines.append(f"| {setting} | {busy} | {bound(setting, busy)}{med(setting, busy):.1f} | {runs} | {alone} "
                         f"| {ratio(setting, sb3_twin(setting), busy)} |")
    atomic_write_text("\n".join(lines) + "\n", Path(args.out))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
