"""Lock-step seeds against single runs of the same sweep: learning curves, final returns, Welch tests.

    python benchmarks/lockstep_equivalence.py SINGLE_SWEEP LOCKSTEP_SWEEP

Both folders are runs of one spec (``benchmarks/tiers/lockstep_equivalence.yaml``), the first
one process per seed, the second with ``--lockstep``. For each method the report gives the
evaluation return at every evaluation step (mean, lowest and highest seed) of both, and a
two-sided Welch t-test of the final returns and of each run's mean over its curve (the same
seeds on both sides, so a paired t-test of the per-seed differences is given too).
"""
from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import ROOT, report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402
from torchrl_ndi.sweeps.report import collect_runs  # noqa: E402


def _runs(sweep_dir: str) -> dict[tuple[str, str], dict[int, object]]:
    """``{(method, setting): {seed: run}}`` of a sweep's finished runs."""
    out: dict[tuple[str, str], dict[int, object]] = {}
    for run in collect_runs(sweep_dir):
        if run.status == "done":
            out.setdefault((run.spec.method, run.spec.setting_name), {})[run.spec.seed] = run
    return out


def _fmt(values: list[float]) -> str:
    return f"{statistics.mean(values):.1f} [{min(values):.1f}, {max(values):.1f}]"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("single")
    p.add_argument("lockstep")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "lockstep_equivalence.md"))
    args = p.parse_args()
    single, lockstep = _runs(args.single), _runs(args.lockstep)
    cells = sorted(set(single) & set(lockstep))
    if not cells:
        raise SystemExit(f"no cell has finished runs in both {args.single} and {args.lockstep}")
    _, _, header = report_header("Lock-step seeds against single runs (issue 20)", "lockstep_equivalence.py", 1)
    lines = [*header, "", f"Single runs: `{args.single}`; lock-step: `{args.lockstep}` "
             "(`benchmarks/tiers/lockstep_equivalence.yaml`, each side run with the sweep runner).", ""]
    for method, setting in cells:
        seeds = sorted(set(single[method, setting]) & set(lockstep[method, setting]))
        a = [single[method, setting][s] for s in seeds]
        b = [lockstep[method, setting][s] for s in seeds]
        steps = sorted(set.intersection(*(set(r.steps) for r in a + b)))
        lines += [f"## {method} ({setting}), seeds {', '.join(map(str, seeds))}", "",
                  "| env steps | single runs: mean [min, max] | lock-step: mean [min, max] |", "|---|---|---|"]
        for step in steps:
            lines.append(f"| {step} | {_fmt([dict(zip(r.steps, r.returns))[step] for r in a])} | "
                         f"{_fmt([dict(zip(r.steps, r.returns))[step] for r in b])} |")
        rows = {"final return": ([r.eval_return for r in a], [r.eval_return for r in b]),
                "mean of the curve": ([statistics.mean(r.returns) for r in a], [statistics.mean(r.returns) for r in b])}
        lines += ["", "| per seed | single runs | lock-step | Welch p (two-sided) | paired p (two-sided) |",
                  "|---|---|---|---|---|"]
        for label, (x, y) in rows.items():
            welch = stats.ttest_ind(x, y, equal_var=False).pvalue
            paired = stats.ttest_rel(x, y).pvalue if len(x) > 1 else float("nan")
            lines.append(f"| {label} | {', '.join(f'{v:.1f}' for v in x)} | {', '.join(f'{v:.1f}' for v in y)} | "
                         f"{welch:.2f} | {paired:.2f} |")
        lines.append("")
    atomic_write_text("\n".join(lines) + "\n", Path(args.out))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
