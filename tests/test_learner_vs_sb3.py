"""benchmarks/learner_vs_sb3.py's report: curve means over shared evaluations, against SB3 and against ours."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import learner_vs_sb3  # noqa: E402


def _curve(root: Path, impl: str, seed: int, values: list[float]) -> None:
    folder = root / "curves" / "Task-v0" / impl / f"seed{seed}" / "eval"
    folder.mkdir(parents=True)
    (folder / "return.csv").write_text("".join(f"{(i + 1) * 10},{v}\n" for i, v in enumerate(values)))


def test_a_variant_of_ours_is_compared_with_ours_over_the_evaluations_both_reached(tmp_path):
    for seed, (sb3, ours) in enumerate([(100, 200), (110, 210), (120, 220)]):
        _curve(tmp_path, "sb3", seed, [sb3] * 4)
        _curve(tmp_path, "ours", seed, [ours] * 4)
    # the variant reached only 2 of the 4 evaluations; its seeds sit far below ours'
    for seed, v in enumerate([10.0, 12.0]):
        _curve(tmp_path, "ours-reference", seed, [v, v + 2])
    learner_vs_sb3.report(argparse.Namespace(out_dir=None, results=str(tmp_path)))
    lines = (tmp_path / "README.md").read_text().splitlines()
    against_ours = [x for x in lines if x.startswith("- ours-reference vs ours")]
    assert len(against_ours) == 1
    line = against_ours[0]
    # curve means over the 2 shared evaluations (10 and 20 steps): 11 and 13 against 200, 210 and 220
    assert line.startswith("- ours-reference vs ours, 2 evaluations up to 20 steps: 11, 13 against 200, 210, 220")
    assert float(line.rsplit("p = ", 1)[1]) < 0.01
    # every implementation is also set against SB3's, and ours is not set against itself
    assert any(x.startswith("- ours vs sb3, 4 evaluations up to 40 steps: 200, 210, 220 against 100, 110, 120")
               for x in lines)
    assert any(x.startswith("- ours-reference vs sb3, 2 evaluations") for x in lines)
    assert not any(x.startswith("- ours vs ours") or x.startswith("- sb3 vs") for x in lines)
