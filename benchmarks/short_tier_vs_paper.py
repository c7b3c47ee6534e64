"""The short tier's normalised scores beside the paper's Table 2 (one demonstration), per task.

    python -m torchrl_ndi.sweeps run benchmarks/tiers/short.yaml --out runs/sweeps/short --parallel 2
    python -m torchrl_ndi.sweeps report runs/sweeps/short --out benchmarks/results/short
    python benchmarks/short_tier_vs_paper.py runs/sweeps/short --out benchmarks/results/short/vs_paper.md

Our score: ``(R - R_random) / (R_expert - R_random)`` with this project's shipped expert and random
policy (manifests), per seed, then mean ± std over seeds. The paper's: the same formula applied to
its Table 2 means, with its own Random and Expert rows (Kim et al., NeurIPS 2021; the rows are
copied from ``shared/paper/README.md``). The paper trains for up to millions of env steps on the
v2-era tasks; the short tier trains 25k env steps on Gymnasium's v5 tasks, so the comparison says
how far a short budget gets, not whether the paper reproduces.
"""
from __future__ import annotations

import argparse
import statistics
from pathlib import Path

from torchrl_ndi.experts import reference_returns
from torchrl_ndi.metrics import normalized_score
from torchrl_ndi.sweeps.report import collect_runs

# Table 2 of the paper: mean returns with one demonstration (its +- spreads are not needed here)
PAPER_TABLE_2 = {
    "Hopper-v5": {"random": 14, "expert": 3567, "bc": 1432, "red": 448, "gail": 3261, "value_dice": 2749,
                  "ndi+made": 3288, "ndi+ebm": 3458},
    "Walker2d-v5": {"random": 1, "expert": 5006, "bc": 1691, "red": 309, "gail": 3957, "value_dice": 3342,
                    "ndi+made": 4518, "ndi+ebm": 5061},
    "HalfCheetah-v5": {"random": -282, "expert": 4142, "bc": 2674, "red": 383, "gail": 3017, "value_dice": 3456,
                       "ndi+made": 4119, "ndi+ebm": 4511},
    "Ant-v5": {"random": -70, "expert": 4362, "bc": 1425, "red": 910, "gail": 2299, "value_dice": 1016,
               "ndi+made": 555, "ndi+ebm": 4293},
    "Humanoid-v5": {"random": 123, "expert": 5417, "bc": 353, "red": 242, "gail": 204, "value_dice": 364,
                    "ndi+made": 6088, "ndi+ebm": 5305},
}
ORDER = ["bc", "red", "gail", "value_dice", "ndi+made", "ndi+ebm"]


def _row_name(method: str, setting: str) -> str:
    if method == "ndi":
        return "ndi+ebm" if "density.model=ebm" in setting else "ndi+made"
    return method


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep_dir")
    p.add_argument("--out", required=True, help="markdown file to write")
    args = p.parse_args()
    runs = [r for r in collect_runs(args.sweep_dir) if r.status == "done"]
    envs = sorted({r.spec.env for r in runs})
    header = "| method | " + " | ".join(f"{e}: ours (seeds) | {e}: paper" for e in envs) + " |"
    lines = ["# Short tier beside the paper's Table 2 (normalised scores, one demonstration)", "",
             __doc__.split("\n\n", 2)[2].strip(), "",
             f"Sweep: `{args.sweep_dir}`; the runs' commands are in `commands.txt` beside the sweep's report.", "",
             header, "|---|" + "---|---|" * len(envs)]
    refs = {env: reference_returns(env) for env in envs}
    for row in ORDER:
        cells = []
        for env in envs:
            ref = refs[env]
            returns = [r.eval_return for r in runs if r.spec.env == env and _row_name(r.spec.method, r.spec.setting_name) == row]
            if returns:
                scores = normalized_score(returns, random_return=ref.random_mean, expert_return=ref.expert_mean).tolist()
                spread = statistics.pstdev(scores) if len(scores) > 1 else 0.0
                cells.append(f"{statistics.mean(scores):.2f} ± {spread:.2f} ({len(scores)})")
            else:
                cells.append("not run yet")
            paper = PAPER_TABLE_2.get(env)
            cells.append("n/a" if paper is None else
                         f"{(paper[row] - paper['random']) / (paper['expert'] - paper['random']):.2f}")
        lines.append(f"| {row} | " + " | ".join(cells) + " |")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
