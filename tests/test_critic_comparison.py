"""benchmarks/critic_comparison.py: each task's fixed-kernel row is set beside the adaptive critic's, seed by seed."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import critic_comparison  # noqa: E402


def _sweep(folder: Path, setting: str, scores: list[float], steps: str, seeds_csv: list[str] | None) -> None:
    folder.mkdir(parents=True)
    slug = setting.replace(",", "-")
    (folder / "runs.csv").write_text("run,status,eval_return,normalized_score,frames,seconds\n" + "".join(
        f"ndi/Task-v0/{slug}/seed{i},done,0,{s},100,1\n" for i, s in enumerate(scores))
        + f"ndi/Task-v0/{slug}/seed9,failed,,,,\n")  # a failed run is not counted
    (folder / "table.csv").write_text("task,method,setting,seeds,return_mean,return_std,normalized_score_mean,"
                                      f'steps_to_threshold\nTask-v0,ndi,"{setting}",3,0,0,0,{steps}\n')
    if seeds_csv is not None:
        (folder / "seeds.csv").write_text("task,method,setting,seed,steps to score 0.9,held,best return,final return\n"
                                          + "".join(f'Task-v0,ndi,"{setting}",{row}\n' for row in seeds_csv))


def test_each_models_rows_are_compared_seed_by_seed(tmp_path, monkeypatch):
    fixed = critic_comparison.SETTINGS["fixed"].format(model="made")
    adaptive = critic_comparison.SETTINGS["adaptive"].format(model="made")
    _sweep(tmp_path / "fixed", fixed, [0.5, 0.7, 0.6], "900 (3 of 3)", None)
    _sweep(tmp_path / "adaptive", adaptive, [0.9, 1.0, 0.8], "500 (2 of 3)",
           ["0,400,3 of 3,1,1", "1,600,1 of 2,1,1", "2,not reached,,1,1"])
    monkeypatch.setattr(critic_comparison, "TASKS", [("Task-v0", "fixed", "adaptive"), ("Other-v0", "none", "none")])
    [line] = critic_comparison.compare(tmp_path)  # no EBM rows, no folders for the other task: one line
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[:4] == ["Task-v0", "made", "0.500, 0.700, 0.600", "0.900, 1.000, 0.800"]
    assert 0.0 < float(cells[4]) < 0.05  # the adaptive seeds all above the fixed ones: Welch p small
    assert cells[5:] == ["900 (3 of 3)", "500 (2 of 3)", "n/a",
                         "s0 400 (3 of 3), s1 600 (1 of 2), s2 not reached"]


def test_a_missing_row_in_the_table_says_which_report_to_write(tmp_path):
    _sweep(tmp_path / "f", "density.model=ebm", [0.1, 0.2], "n/a", None)
    with pytest.raises(ValueError, match="run its sweep's report first"):
        critic_comparison.steps_cell(tmp_path / "f", "density.model=made")
