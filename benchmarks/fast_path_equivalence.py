"""Learning curves of the fast SAC path against the reference path, from one sweep.

    python -m torchrl_ndi.sweeps run benchmarks/tiers/fast_path_equivalence.yaml --out runs/sweeps/equivalence
    python benchmarks/fast_path_equivalence.py runs/sweeps/equivalence

Writes the sweep's standard report (table, curves, commands) and ``equivalence.md``: the evaluation
return of each path at every evaluation step (mean, lowest and highest seed), a two-sided Welch
t-test of the final returns and of each run's mean over its curve, and each run's wall time.
The two paths run the same seeds with the same settings in the same sweep, one run at a time.
"""
from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from scipy import stats

from torchrl_ndi.sweeps.report import collect_runs, write_report

ROOT = Path(__file__).resolve().parents[1]


def _path_name(setting: str) -> str:
    return "fast" if "sac.implementation=fused" in setting else "reference"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep_dir")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "fast_path_equivalence"))
    args = p.parse_args()
    out = Path(args.out)
    write_report(args.sweep_dir, out_dir=out, title="Fast SAC path vs reference path: NDI + MADE, Hopper-v5")

    runs = [r for r in collect_runs(args.sweep_dir) if r.status == "done"]
    paths = {name: [r for r in runs if _path_name(r.spec.setting_name) == name] for name in ("reference", "fast")}
    if not all(paths.values()):
        raise SystemExit(f"need finished runs of both paths, got { {k: len(v) for k, v in paths.items()} }")
    steps = sorted(set.intersection(*(set(r.steps) for r in runs)))
    lines = ["# Fast SAC path vs reference path (issue 6)", "",
             f"Sweep `{args.sweep_dir}` (`benchmarks/tiers/fast_path_equivalence.yaml`); runs, commands and "
             "provenance are in `table.md` and `commands.txt` beside this file.", "",
             "- reference: TorchRL's `SACLoss`, three Adam optimisers, the actor itself as the collection policy",
             "- fast: `FusedSACLoss` with bfloat16 matmuls, one Adam with three groups, `TanhNormalSampler`", "",
             "Both store `log q` at write time (the same numbers as computing it at sample time). "
             "Each run used 1 torch thread, one run at a time beside one other 1-thread job.", "",
             "| env steps | reference: mean [min, max] | fast: mean [min, max] |", "|---|---|---|"]
    for step in steps:
        cells = []
        for name in ("reference", "fast"):
            values = [dict(zip(r.steps, r.returns))[step] for r in paths[name]]
            cells.append(f"{statistics.mean(values):.1f} [{min(values):.1f}, {max(values):.1f}]")
        lines.append(f"| {step} | {cells[0]} | {cells[1]} |")
    final = {name: [r.eval_return for r in rs] for name, rs in paths.items()}
    area = {name: [statistics.mean(r.returns) for r in rs] for name, rs in paths.items()}
    seconds = {name: [r.seconds for r in rs] for name, rs in paths.items()}
    p_final = stats.ttest_ind(final["fast"], final["reference"], equal_var=False).pvalue
    p_area = stats.ttest_ind(area["fast"], area["reference"], equal_var=False).pvalue
    lines += ["", "| | reference | fast |", "|---|---|---|",
              f"| final return per seed | {', '.join(f'{x:.1f}' for x in final['reference'])} "
              f"| {', '.join(f'{x:.1f}' for x in final['fast'])} |",
              f"| mean of each run's curve | {', '.join(f'{x:.1f}' for x in area['reference'])} "
              f"| {', '.join(f'{x:.1f}' for x in area['fast'])} |",
              f"| wall time per run (s) | {', '.join(f'{x:.0f}' for x in seconds['reference'])} "
              f"| {', '.join(f'{x:.0f}' for x in seconds['fast'])} |", "",
              f"Welch two-sided p-value, final returns: {p_final:.2f}; curve means: {p_area:.2f}. "
              f"Median wall time ratio reference / fast: "
              f"{statistics.median(seconds['reference']) / statistics.median(seconds['fast']):.2f}."]
    (out / "equivalence.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
