"""The adaptive kernel MI critic against the fixed kernel at the paper's lambda_f = 0.005 (issue 15).

Only the adaptive critic (``reward.critic=adaptive``) gives ``lambda_f`` the scale the paper's weights imply
(``benchmarks/results/mi_scale.md``: at 0.1 it moves the reward by 0.52 a step, the fixed kernel by 0.07); this
reads whether it costs task return at the paper's 0.005 on the oracle tiers' tasks, from their committed sweep
results, the evidence on which it became the default critic: each task's rows of the then-default fixed kernel
(``reward.critic=fixed``, in the ``*_candidate`` sweeps, setting ``reward.occupancy_entropy=0.0``: the default)
beside the adaptive critic's (``benchmarks/tiers/oracle_*_adaptive_critic.yaml``), the same seeds, budget and
other settings. Per density model: the final normalised score of each seed, Welch's two-sided
test of the two rows' seeds, the mean steps to 0.9 of the expert's score, and, where both sweeps wrote
per-seed results (``seeds.csv``), each seed's steps and how many evaluations held the level.

    python benchmarks/critic_comparison.py --out benchmarks/results/critic_comparison.md
"""
from __future__ import annotations

import argparse
import csv
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402
from torchrl_ndi.sweeps import setting_folder  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"
#: (task, results folder of the fixed-kernel sweep, of the adaptive critic's)
TASKS = [
    ("torchrl_ndi/PointReach-v0", "oracle_point_reach_candidate", "oracle_point_reach_adaptive_critic"),
    ("InvertedPendulum-v5", "oracle_inverted_pendulum_candidate", "oracle_inverted_pendulum_adaptive_critic"),
    ("InvertedDoublePendulum-v5", "oracle_inverted_double_pendulum_candidate",
     "oracle_inverted_double_pendulum_adaptive_critic"),
]
#: each critic's setting, as the sweeps name it, per density model
SETTINGS = {"fixed": "density.model={model},reward.occupancy_entropy=0.0",
            "adaptive": "density.model={model},reward.critic=adaptive"}


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def final_scores(folder: Path, setting: str) -> dict[int, float]:
    """``{seed: final normalised score}`` of a sweep's finished runs of one setting (its ``runs.csv``)."""
    slug = setting_folder(setting)  # the setting's folder in the run ids, as the sweep wrote them
    found = {}
    for row in _rows(folder / "runs.csv"):
        *_, run_setting, seed = row["run"].split("/")
        if run_setting == slug and row["status"] == "done":
            found[int(seed.removeprefix("seed"))] = float(row["normalized_score"])
    return found


def steps_cell(folder: Path, setting: str) -> str:
    """The table's steps-to-threshold cell of one setting (mean over the seeds that reached it, and how many)."""
    for row in _rows(folder / "table.csv"):
        if row["setting"] == setting:
            return row["steps_to_threshold"]
    raise ValueError(f"{folder / 'table.csv'} has no row with setting {setting!r}; run its sweep's report first.")


def per_seed(folder: Path, setting: str) -> str:
    """Each seed's steps to the level and evaluations held (``seeds.csv``), or ``n/a`` where not written."""
    path = folder / "seeds.csv"
    if not path.exists():
        return "n/a"
    rows = [r for r in _rows(path) if r["setting"] == setting]
    steps = next((k for k in rows[0] if k.startswith("steps to")), None) if rows else None
    cells = [f"s{r['seed']} {r[steps]}" + (f" ({r['held']})" if r["held"] else "") for r in rows]
    return ", ".join(cells) or "n/a"


def compare(results: Path = RESULTS) -> list[str]:
    """The comparison's table rows, one per task and density model whose two sweeps are both committed."""
    from scipy import stats

    lines = []
    for task, fixed_dir, adaptive_dir in TASKS:
        fixed_dir, adaptive_dir = results / fixed_dir, results / adaptive_dir
        if not (fixed_dir / "runs.csv").exists() or not (adaptive_dir / "runs.csv").exists():
            continue
        for model in ("made", "ebm"):
            settings = {k: v.format(model=model) for k, v in SETTINGS.items()}
            fixed, adaptive = (final_scores(fixed_dir, settings["fixed"]), final_scores(adaptive_dir, settings["adaptive"]))
            if len(fixed) < 2 or len(adaptive) < 2:
                continue
            same = statistics.pvariance(fixed.values()) == 0 and statistics.pvariance(adaptive.values()) == 0
            welch = ("n/a (no spread)" if same else
                     f"{stats.ttest_ind(list(fixed.values()), list(adaptive.values()), equal_var=False).pvalue:.2f}")
            lines.append(f"| {task} | {model} | "
                         + ", ".join(f"{fixed[s]:.3f}" for s in sorted(fixed)) + " | "
                         + ", ".join(f"{adaptive[s]:.3f}" for s in sorted(adaptive)) + f" | {welch} | "
                         f"{steps_cell(fixed_dir, settings['fixed'])} | {steps_cell(adaptive_dir, settings['adaptive'])} | "
                         f"{per_seed(fixed_dir, settings['fixed'])} | {per_seed(adaptive_dir, settings['adaptive'])} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=RESULTS / "critic_comparison.md")
    args = parser.parse_args()
    lines = compare()
    if not lines:
        raise SystemExit("No task has both sweeps' results committed; run the tiers named in TASKS first.")
    _, _, header = report_header("The adaptive MI critic against the fixed kernel at lambda_f = 0.005",
                                 Path(__file__).name, threads=1)
    text = "\n".join([
        *header, "",
        "From the committed sweep results named in the script (each sweep's own report gives its machine, date and "
        "commands). Plain NDI, 1 demonstration, the library's other defaults; final normalised "
        "score of each seed (seeds 0, 1, 2), Welch's two-sided test of the two rows, mean steps to 0.9 over the "
        "seeds that reached it, and per seed the steps and the evaluations at or above 0.9 from the first one on.",
        "", "| task | density | fixed kernel: final score | adaptive: final score | Welch p | fixed: steps to 0.9 "
        "| adaptive: steps to 0.9 | fixed: per seed (held) | adaptive: per seed (held) |",
        "|---|---|---|---|---|---|---|---|---|", *lines, ""])
    atomic_write_text(text, args.out)


if __name__ == "__main__":
    main()
