"""benchmarks/ndi_hopper.py: lock-step twins run all their seeds in one process and are compared with their single runs."""
from __future__ import annotations

import shutil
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
    # steps to 0.9 within the evaluations compared too: seed 0's single run crosses only at 30
    assert "steps to 0.9 single not yet, 20, lock-step not yet, 20" in line


def test_plain_rows_are_compared_with_the_oracle_and_accelerated_rows_are_not():
    plain, accelerated = "skip-50+occupancy-entropy", "expert-replay+off-support-relative"
    oracle = {0: {10: 100.0, 20: 300.0}, 1: {10: 200.0, 20: 500.0}, 2: {10: 150.0, 20: 400.0}}
    curves = {(plain, "made"): {0: {10: 100.0, 20: 400.0, 30: 50.0}, 1: {10: 300.0, 20: 340.0}},
              (accelerated, "made"): {0: {10: 390.0, 20: 400.0}, 1: {10: 395.0, 20: 400.0}},
              ("bc-pretrain", "ebm"): {0: {10: 1.0}, 1: {10: 2.0}},
              ("plain", "ebm"): {0: {10: 1.0, 20: 2.0}}}  # one seed: no test
    lines = ndi_hopper._against_oracle(curves, oracle, norm=lambda r: r / 400.0)
    rows = [x for x in lines if x.startswith("| ") and not x.startswith("| row")]
    [row] = rows
    cells = [c.strip() for c in row.strip("|").split("|")]
    # evaluations 10 and 20: the row's seeds average 250 and 320, the oracle's 200, 350 and 275
    assert cells[:4] == [f"{plain}, made", "2 (10-20)", "250, 320", "200, 350, 275"]
    assert cells[5:] == ["20, not yet", "not yet, 20, 20"]
    assert ndi_hopper._against_oracle(curves, {0: oracle[0]}, norm=lambda r: r / 400.0) == []  # one oracle seed


def test_table7_rows_are_set_beside_their_twins_at_the_papers_weight_and_the_critic_beside_the_fixed_one():
    base = "skip-50+occupancy-entropy"
    same_critic, adaptive = base + "+lambda-f-0.1", base + "+adaptive-critic+lambda-f-0.1"
    curves = {(base, "made"): {1: {10: 200.0, 20: 400.0, 30: 380.0}, 2: {10: 100.0, 20: 300.0, 30: 360.0}},
              (same_critic, "made"): {1: {10: 150.0, 20: 250.0}},
              (adaptive, "made"): {1: {10: 50.0, 20: 100.0, 30: 130.0}, 2: {10: 90.0, 20: 110.0, 30: 100.0}},
              (adaptive, "ebm"): {1: {10: 5.0}}}  # no EBM twin: no line
    lines = ndi_hopper._lambda_f_twins(curves, norm=lambda r: r / 400.0)
    rows = {tuple(c.strip() for c in x.strip("|").split("|")[:2]): [c.strip() for c in x.strip("|").split("|")]
            for x in lines if x.startswith("| ") and not x.startswith("| row")}
    assert set(rows) == {(f"{same_critic}, made", base), (f"{adaptive}, made", base)}
    # the fixed-critic row: its own twin, evaluations 10-20 only (its one seed stopped at 20)
    assert rows[(f"{same_critic}, made", base)][2:7] == ["weight", "2 (10-20)", "s1 200", "s1 300, s2 200",
                                                          "not yet"]
    # the adaptive row has no adaptive twin: set beside the fixed-kernel one, and the line says so
    cells = rows[(f"{adaptive}, made", base)]
    assert cells[2].startswith("weight and critic") and cells[3] == "3 (10-30)"
    assert cells[4] == "s1 93, s2 100" and cells[5].startswith("s1 327, s2 253; Welch p = ")
    # both rows ran seeds 1 and 2: the paired test too (gaps -233 and -153, t = -4.83 on 1 degree of freedom)
    assert cells[5].endswith(", paired p = 0.13")
    assert cells[6:] == ["not yet, not yet", "20, 30"]
    assert ndi_hopper._lambda_f_twins({(adaptive, "made"): curves[(adaptive, "made")]}, norm=abs) == []
    # with the adaptive critic's own row at 0.005: the 0.1 row beside both twins, and that row beside the fixed one
    adaptive_005 = base + "+adaptive-critic"
    curves[(adaptive_005, "made")] = {1: {10: 210.0, 20: 390.0, 30: 400.0}}
    rows = {tuple(c.strip() for c in x.strip("|").split("|")[:2]): [c.strip() for c in x.strip("|").split("|")]
            for x in ndi_hopper._lambda_f_twins(curves, norm=lambda r: r / 400.0)
            if x.startswith("| ") and not x.startswith("| row")}
    assert set(rows) == {(f"{same_critic}, made", base), (f"{adaptive}, made", base),
                         (f"{adaptive}, made", adaptive_005), (f"{adaptive_005}, made", base)}
    assert rows[(f"{adaptive}, made", adaptive_005)][2] == "weight"
    assert rows[(f"{adaptive}, made", adaptive_005)][5] == "s1 333"  # one seed: no Welch test
    assert rows[(f"{adaptive_005}, made", base)][2].startswith("critic")
    assert rows[(f"{adaptive_005}, made", base)][4:7] == ["s1 333", "s1 327, s2 253", "20"]


def _fake_run(run: Path, returns: dict[int, float]) -> None:
    scalars = run / "logs" / "scalars"
    for name, rows in {"eval/return.csv": returns, "train/loss_actor.csv": {10000: -50.0, 20000: -80.0}}.items():
        (scalars / name).parent.mkdir(parents=True, exist_ok=True)
        (scalars / name).write_text("".join(f"{k},{v}\n" for k, v in rows.items()))
    (run / ".hydra").mkdir(parents=True)
    (run / ".hydra" / "overrides.yaml").write_text("- seed=0\n")
    (run / "reward_diagnostic.md").write_text("# reward diagnostic\n")


def _report_cells(runs: Path, results: Path, row: str) -> list[str]:
    """Run the report on ``runs`` and return the cells of ``row``'s MADE line in its first table."""
    ndi_hopper.main(["report", str(runs), "--results", str(results)])
    line = next(x for x in (results / "README.md").read_text().splitlines() if x.startswith(f"| {row}, made |"))
    return [c.strip() for c in line.strip("|").split("|")]


def test_report_copies_each_run_and_tabulates_first_crossings_of_0_9(tmp_path):
    row, ref = "off-support-relative", ndi_hopper.reference_returns("Hopper-v5")
    at90 = ref.random_mean + 0.9 * (ref.expert_mean - ref.random_mean)
    _fake_run(tmp_path / "runs" / row / "Hopper-v5" / "made_seed0", {10000: 1000.0, 20000: at90 + 1, 30000: 500.0})
    _fake_run(tmp_path / "runs" / row / "Hopper-v5" / "made_seed1", {10000: 1000.0, 20000: 1010.0})
    results = tmp_path / "results"
    cells = _report_cells(tmp_path / "runs", results, row)
    for seed in (0, 1):
        copied = results / "curves" / f"{row}_made_seed{seed}"
        # the reward diagnostic and the overrides travel with the curves: the results page quotes them
        assert (copied / "reward_diagnostic.md").read_text() == "# reward diagnostic\n"
        assert (copied / "overrides.yaml").exists() and (copied / "eval" / "return.csv").exists()
    # the first table's row (the oracle's table, from the committed oracle curves, has one too)
    assert cells[1:4] == ["2", "30000, 20000", "500, 1010"]
    # first crossing, and seed 0 fell back below 0.9 at 30000; peak Q = -min(actor loss)
    assert cells[5] == "20000 (held 1 of 2), not yet" and cells[6] == "80, 80"


def test_report_keeps_a_finished_runs_final_evaluation_and_none_for_an_unfinished_one(tmp_path):
    import json

    import torch

    row = "off-support-relative"
    for seed, last in ((0, 1500.0), (1, 1400.0)):
        _fake_run(tmp_path / "runs" / row / "Hopper-v5" / f"made_seed{seed}", {10000: 1000.0, 20000: last})
    # seed 0 finished: the example's final evaluation, beside the actor's weights
    torch.save({"actor": {"w": torch.zeros(3)}, "frames": 20000, "eval_return": 1498.5,
                "imitation_kl_normalized": torch.tensor(0.25)},
               tmp_path / "runs" / row / "Hopper-v5" / "made_seed0" / "final_policy.pt")
    results = tmp_path / "results"
    ndi_hopper.main(["report", str(tmp_path / "runs"), "--results", str(results)])
    final = json.loads((results / "curves" / f"{row}_made_seed0" / ndi_hopper.FINAL_EVALUATION).read_text())
    assert final == {"frames": 20000, "eval_return": 1498.5, "imitation_kl_normalized": 0.25}
    assert not (results / "curves" / f"{row}_made_seed1" / ndi_hopper.FINAL_EVALUATION).exists()


def test_a_best_return_just_short_of_0_9_never_reads_as_0_90(tmp_path):
    row, ref = "off-support-relative", ndi_hopper.reference_returns("Hopper-v5")
    short = ref.random_mean + 0.8996 * (ref.expert_mean - ref.random_mean)
    _fake_run(tmp_path / "runs" / row / "Hopper-v5" / "made_seed0", {10000: 1000.0, 20000: short})
    cells = _report_cells(tmp_path / "runs", tmp_path / "results", row)
    assert cells[4] == f"{short:.0f} (0.899)" and cells[5] == "not yet"


def test_pack_keeps_each_run_without_its_replay_buffer_and_unpack_never_goes_back(tmp_path, capsys):
    import torch

    from torchrl_ndi.training import Checkpointer, checkpoint_frames

    row = "off-support-relative"
    runs, light = tmp_path / "runs", tmp_path / "light"
    for seed, frames in ((0, 30000), (1, 20000)):
        run = runs / row / "Hopper-v5" / f"made_seed{seed}"
        _fake_run(run, {10000: 1000.0})
        Checkpointer(run / "checkpoint.pt").save({"net": torch.nn.Linear(2, 2), "replay_buffer": torch.nn.Linear(9, 9)},
                                                 frames=frames)
        (run / "replay_buffer").mkdir()
        (run / "replay_buffer" / "block00000_000001.pt").write_bytes(b"x" * 4096)
    ndi_hopper.main(["pack", str(runs), "--into", str(light)])
    for seed, frames in ((0, 30000), (1, 20000)):
        packed = light / row / "Hopper-v5" / f"made_seed{seed}"
        assert checkpoint_frames(packed) == frames and not (packed / "replay_buffer").exists()
        assert (packed / "logs" / "scalars" / "eval" / "return.csv").exists()
    # seed 0's folder went on past its pack and stays; seed 1's is gone and comes back from its pack
    Checkpointer(runs / row / "Hopper-v5" / "made_seed0" / "checkpoint.pt").save({"net": torch.nn.Linear(2, 2)},
                                                                                 frames=40000)
    shutil.rmtree(runs / row / "Hopper-v5" / "made_seed1")
    capsys.readouterr()
    ndi_hopper.main(["unpack", str(runs), "--into", str(light)])
    out = capsys.readouterr().out
    assert "made_seed0: left as it is (checkpoint at 40000 frames)" in out
    assert checkpoint_frames(runs / row / "Hopper-v5" / "made_seed0") == 40000
    restored = runs / row / "Hopper-v5" / "made_seed1"
    assert checkpoint_frames(restored) == 20000 and (restored / "reward_diagnostic.md").exists()
    assert "replay_buffer" not in torch.load(restored / "checkpoint.pt", weights_only=True)["objects"]


def test_pack_keeps_a_lockstep_group_with_its_seeds_folders(tmp_path, capsys):
    import torch

    from torchrl_ndi.training import Checkpointer, checkpoint_frames

    row = "expert-replay+off-support-relative+lockstep"
    runs, light = tmp_path / "runs", tmp_path / "light"
    task = runs / row / "Hopper-v5"
    group = task / "made_lockstep_seeds0-1"
    Checkpointer(group / "checkpoint.pt").save({"net": torch.nn.Linear(2, 2), "replay_buffer": torch.nn.Linear(9, 9)},
                                               frames=20000)
    (group / ".hydra").mkdir()
    # as Hydra writes it: the seed folders' names still to be resolved
    (group / ".hydra" / "config.yaml").write_text("density:\n  model: made\nlockstep:\n  seeds: [0, 1]\n"
                                                  "  seed_dir: ${density.model}_seed{seed}\n")
    for seed in (0, 1):
        _fake_run(task / f"made_seed{seed}", {10000: 1000.0, 20000: 2000.0})  # its logs, no checkpoint
    ndi_hopper.main(["pack", str(runs), "--into", str(light)])
    out = capsys.readouterr().out
    assert "made_lockstep_seeds0-1: checkpoint at 20000 frames, with made_seed0, made_seed1" in out
    assert "not packed" not in out  # the seeds' folders went with their group's
    shutil.rmtree(runs)
    ndi_hopper.main(["unpack", str(runs), "--into", str(light)])
    assert checkpoint_frames(group) == 20000
    for seed in (0, 1):
        assert (task / f"made_seed{seed}" / "logs" / "scalars" / "eval" / "return.csv").read_text() == \
            "10000,1000.0\n20000,2000.0\n"


def test_rows_that_name_no_critic_still_run_the_fixed_kernel_they_were_measured_with(tmp_path):
    # the example's default critic is the adaptive one since these rows began; a row that names no critic pins the
    # fixed kernel, so its command still runs (and, since a run folder refuses a changed config, resumes) its runs
    from hydra import compose, initialize_config_dir

    skip = "skip-50+log-soft-floor+ceiling+off-support-relative+occupancy-entropy"
    expected = {"plain": "fixed", skip: "fixed", skip + ndi_hopper.ADAPTIVE_CRITIC: "adaptive",
                skip + "+adaptive-critic+lambda-f-0.1": "adaptive"}
    config_dir = ndi_hopper.ROOT / "examples" / "config"
    with initialize_config_dir(config_dir=str(config_dir), version_base="1.3"):
        assert compose("ndi_sac").reward.critic == "adaptive"  # the example's default
        for row, critic in expected.items():
            cmd = ndi_hopper.command(row, [0], tmp_path, "Hopper-v5", "made", 1000)
            assert sum(o.startswith("reward.critic=") for o in cmd) == 1  # one critic per command, no override fight
            assert compose("ndi_sac", overrides=cmd[2:]).reward.critic == critic, row


def test_bc_pretraining_rows_are_their_skip_twins_plus_table_8s_epochs_and_never_plain(tmp_path):
    # Table 8's acceleration on the skip rows: the twin's every override plus the paper's 100 epochs, composed into a
    # config that pre-trains; the report sets these rows apart from plain NDI (never beside the oracle as plain NDI)
    from hydra import compose, initialize_config_dir

    config_dir = ndi_hopper.ROOT / "examples" / "config"
    for twin, model in (("skip-50+log-soft-floor+ceiling+off-support-relative+occupancy-entropy", "made"),
                        ("skip-50+fit-16k-updates+dsm-0.3+log-soft-floor+ceiling+off-support-relative+occupancy-entropy",
                         "ebm")):
        row = twin + "+bc-pretrain"
        assert ndi_hopper.VARIANTS[row] == [*ndi_hopper.VARIANTS[twin], "bc_pretrain.epochs=100"]
        cmd = ndi_hopper.command(row, [0], tmp_path, "Hopper-v5", model, 1000)
        with initialize_config_dir(config_dir=str(config_dir), version_base="1.3"):
            cfg = compose("ndi_sac", overrides=cmd[2:])
        assert cfg.bc_pretrain.epochs == 100 and cfg.demonstrations.skip_first_steps == 50
        seeds = {0: {10: 100.0, 20: 300.0}, 1: {10: 200.0, 20: 500.0}}
        lines = ndi_hopper._against_oracle({(twin, model): seeds, (row, model): seeds}, seeds, norm=lambda r: r / 400.0)
        assert [x.split(",")[0] for x in lines if x.startswith(f"| {twin}")] == [f"| {twin}"]  # the twin, not the row


def test_bc_pretraining_row_is_set_beside_its_twin_seed_by_seed_on_the_evaluations_both_reached():
    twin = "skip-50+log-soft-floor+ceiling+off-support-relative+occupancy-entropy"
    pretrained = {0: {10: 300.0, 20: 380.0, 30: 390.0}, 2: {10: 100.0}}
    plain = {0: {10: 100.0, 20: 200.0, 30: 400.0, 40: 400.0}, 1: {10: 50.0}}
    curves = {(twin, "made"): plain, (twin + ndi_hopper.BC_PRETRAIN, "made"): pretrained}
    lines = ndi_hopper._bc_pretrain_twins(curves, norm=lambda r: r / 400.0)
    [row] = [x for x in lines if x.startswith(f"| {twin}, made |")]  # seed 0 only: the one both rows ran
    cells = [c.strip() for c in row.strip("|").split("|")]
    # 10-30 are shared; means (300+380+390)/3 = 357 and (100+200+400)/3 = 233; 0.75 (300) at 10 against 30;
    # 0.9 (360) at 20 against 30
    assert cells[1:] == ["0", "3 (10-30)", "357", "233", "10, 30", "20, 30"]
    assert not [x for x in lines if "paired t-test" in x]  # one shared seed: no test
    # two shared seeds, each on its own shared evaluations: gaps 356.7 - 233.3 = 123.3 and 100 - 50 = 50, mean +87;
    # the paired test is the one-sample t-test of the gaps (mean 86.7, sd 51.9: t = 2.36, p = 0.25)
    pretrained[1] = {10: 100.0, 20: 0.0}
    lines = ndi_hopper._bc_pretrain_twins(curves, norm=lambda r: r / 400.0)
    assert len([x for x in lines if x.startswith(f"| {twin}, made |")]) == 2
    [summary] = [x for x in lines if "paired t-test" in x]
    assert summary.startswith(f"{twin}, made: over 2 seeds") and "+87 on average" in summary and "p = 0.25" in summary
    # no twin, no line: a pre-trained row is never compared with anything but its own twin
    assert ndi_hopper._bc_pretrain_twins({(twin + ndi_hopper.BC_PRETRAIN, "made"): pretrained}, norm=abs) == []
