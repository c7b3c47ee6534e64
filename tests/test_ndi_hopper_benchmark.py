"""benchmarks/ndi_hopper.py: lock-step twins run all their seeds in one process and are compared with their single runs."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import ndi_hopper  # noqa: E402


def test_a_lockstep_row_runs_its_seeds_in_one_process_and_a_single_row_one_seed(tmp_path):
    row = "expert-replay+off-support-relative"
    cmd = ndi_hopper.command(row + ndi_hopper.LOCKSTEP, [0, 1, 2], tmp_path, "Hopper-v5", "made", 1000, threads=2)
    assert cmd[1] == "examples/ndi_sac_lockstep.py" and "lockstep.seeds=[0,1,2]" in cmd and "threads=2" in cmd
    assert set(ndi_hopper.VARIANTS[row]) <= set(cmd)  # the twin's overrides
    single = ndi_hopper.command(row, [4], tmp_path, "Hopper-v5", "made", 1000)
    assert single[1] == "examples/ndi_sac.py" and "seed=4" in single and "threads=1" in single
    with pytest.raises(SystemExit, match="one seed per command"):
        ndi_hopper.command(row, [0, 1], tmp_path, "Hopper-v5", "made", 1000)


def test_lockstep_twin_line_compares_curve_means_over_the_evaluations_all_reached():
    row = "expert-replay+off-support-relative"
    single = {0: {10: 100.0, 20: 300.0, 30: 900.0}, 1: {10: 200.0, 20: 400.0}}
    lockstep = {0: {10: 110.0, 20: 290.0}, 1: {10: 190.0, 20: 420.0, 30: 50.0}}
    curves = {(row, "made"): single, (row + ndi_hopper.LOCKSTEP, "made"): lockstep}
    [line] = [x for x in ndi_hopper._lockstep_twins(curves, norm=lambda r: r / 400.0) if x]
    # the evaluations at 10 and 20 only: means 200 and 300 single, 200 and 305 lock-step
    assert "the 2 evaluations 10-20" in line
    assert "curve means single 200, 300, lock-step 200, 305" in line
    assert "steps to 0.9 single 30, 20, lock-step not yet, 20" in line
