"""Learning curves of the fast SAC path against the reference path, from one sweep.

    python -m torchrl_ndi.sweeps run benchmarks/tiers/fast_path_equivalence.yaml --out runs/sweeps/equivalence
    python benchmarks/fast_path_equivalence.py runs/sweeps/equivalence

Writes the sweep's standard report (table, curves, commands) and ``equivalence.md``: the evaluation
return of each path at every evaluation step (mean, lowest and highest seed), a two-sided Welch
t-test of the final returns and of each run's mean over its curve, and each run's wall time.
The paths run the same seeds with the same settings in the same sweep, 1 torch thread per run.
"""
from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from scipy import stats

from torchrl_ndi.sweeps.report import collect_runs, write_report

ROOT = Path(__file__).resolve().parents[1]


NAMES = ("reference", "fast float32", "fast")


def _path_name(setting: str) -> str:
    if "sac.implementation=fused" not in setting:
        return "reference"
    return "fast float32" if "sac.matmul_dtype=float32" in setting else "fast"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep_dir")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "fast_path_equivalence"))
    args = p.parse_args()
    out = Path(args.out)
    write_report(args.sweep_dir, out_dir=out, title="Fast SAC path vs reference path: NDI + MADE, Hopper-v5")

    runs = [r for r in collect_runs(args.sweep_dir) if r.status == "done"]
    paths = {name: [r for r in runs if _path_name(r.spec.setting_name) == name] for name in NAMES}
    paths = {name: rs for name, rs in paths.items() if rs}
    if "reference" not in paths or len(paths) < 2:
        raise SystemExit(f"need finished runs of the reference and a fast path, got { {k: len(v) for k, v in paths.items()} }")
    steps = sorted(set.intersection(*(set(r.steps) for r in runs)))
    lines = ["# Fast SAC path vs reference path (issue 6)", "",
             f"Sweep `{args.sweep_dir}` (`benchmarks/tiers/fast_path_equivalence.yaml`); runs, commands and "
             "provenance are in `table.md` and `commands.txt` beside this file.", "",
             "- reference: TorchRL's `SACLoss`, three Adam optimisers, the actor itself as the collection policy",
             "- fast: `FusedSACLoss` with bfloat16 matmuls (float32 output layers), one Adam with three groups, "
             "`TanhNormalSampler` (the default)",
             "- fast float32: the same with float32 matmuls", "",
             "Both store `log q` at write time (the same numbers as computing it at sample time). "
             "Each run used 1 torch thread beside one other 1-thread job (another run of this sweep or an "
             "expert's training), so wall times compare the paths under the same load.", "",
             "| env steps | " + " | ".join(f"{n}: mean [min, max]" for n in paths) + " |",
             "|---|" + "---|" * len(paths)]
    for step in steps:
        cells = []
        for name in paths:
            values = [dict(zip(r.steps, r.returns))[step] for r in paths[name]]
            cells.append(f"{statistics.mean(values):.1f} [{min(values):.1f}, {max(values):.1f}]")
        lines.append(f"| {step} | " + " | ".join(cells) + " |")
    rows = {"final return per seed": {n: [r.eval_return for r in rs] for n, rs in paths.items()},
            "mean of each run's curve": {n: [statistics.mean(r.returns) for r in rs] for n, rs in paths.items()},
            "wall time per run (s)": {n: [r.seconds for r in rs] for n, rs in paths.items()}}
    lines += ["", "| | " + " | ".join(paths) + " |", "|---|" + "---|" * len(paths)]
    for label, by_path in rows.items():
        digits = 0 if label.startswith("wall") else 1
        lines.append(f"| {label} | " + " | ".join(", ".join(f"{x:.{digits}f}" for x in by_path[n]) for n in paths) + " |")
    lines.append("")
    ref_time = statistics.median(rows["wall time per run (s)"]["reference"])
    for name in paths:
        if name == "reference":
            continue
        p_final = stats.ttest_ind(rows["final return per seed"][name], rows["final return per seed"]["reference"],
                                  equal_var=False).pvalue
        p_area = stats.ttest_ind(rows["mean of each run's curve"][name], rows["mean of each run's curve"]["reference"],
                                 equal_var=False).pvalue
        lines.append(f"- {name} vs reference: Welch two-sided p = {p_final:.2f} (final returns), {p_area:.2f} (curve "
                     f"means); median wall time, reference / {name}: "
                     f"{ref_time / statistics.median(rows['wall time per run (s)'][name]):.2f}")
    (out / "equivalence.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
