"""The sweep harness: spec expansion, the runner (local and Ray, skip and resume), and the report."""
from __future__ import annotations

import csv
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch
import yaml

from torchrl_ndi.envs import POINT_REACH_ID
from torchrl_ndi.experts import reference_returns
from torchrl_ndi.sweeps import RunSpec, SweepSpec, run_sweep
from torchrl_ndi.sweeps.report import collect_runs, write_report
from torchrl_ndi.sweeps.__main__ import main as sweeps_cli

ROOT = Path(__file__).resolve().parents[1]
BC = {"bc.epochs": 20, "bc.hidden_sizes": [16, 16], "eval.episodes": 2, "progress": False, "threads": 1}


def test_spec_expands_the_product_and_rejects_bad_specs(tmp_path):
    spec = SweepSpec(name="t", methods=["ndi", "gail"], envs=["A", "B"], seeds=[0, 1, 2],
                     grid={"reward.lambda_f": [0.0, 0.01], "bc_pretrain.epochs": [0, 100]},
                     grid_methods={"reward.lambda_f": ["ndi"]}, overrides={"threads": 1},
                     method_overrides={"gail": {"discriminator.gradient_penalty": 10}})
    runs = spec.runs()
    assert len(runs) == 2 * 3 * (4 + 2)  # ndi: 2 x 2 settings; gail: only bc_pretrain's 2
    assert len({r.run_id for r in runs}) == len(runs)
    gail = [r for r in runs if r.method == "gail"][0]
    assert "reward.lambda_f" not in gail.settings and gail.overrides["discriminator.gradient_penalty"] == 10
    cmd = gail.command("python", tmp_path / "x", ROOT / "examples")
    assert cmd[1].endswith("gail_sac.py") and f"hydra.run.dir='{tmp_path / 'x'}'" in cmd and "env.name=A" in cmd
    with pytest.raises(ValueError, match="Unknown methods"):
        SweepSpec(name="t", methods=["dqn"], envs=["A"], seeds=[0])
    with pytest.raises(ValueError, match="at least one entry in seeds"):
        SweepSpec(name="t", methods=["bc"], envs=["A"], seeds=[])
    with pytest.raises(ValueError, match="not in grid"):
        SweepSpec(name="t", methods=["bc"], envs=["A"], seeds=[0], grid_methods={"x": ["bc"]})
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: t\nmethods: [bc]\nenvs: [A]\nseeds: [0]\nsedes: [1]\n")
    with pytest.raises(ValueError, match="Valid keys"):
        SweepSpec.from_yaml(bad)
    with pytest.raises(FileNotFoundError, match="examples_dir"):
        gail.command("python", tmp_path, tmp_path)


def test_a_mapping_grid_value_sets_several_overrides_at_once(tmp_path):
    spec = SweepSpec.from_yaml(ROOT / "benchmarks" / "tiers" / "fast_path_equivalence.yaml")
    runs = spec.runs()
    assert len(runs) == 3 * 6
    reference = [r for r in runs if r.settings.get("sac.implementation") == "torchrl"]
    assert len(reference) == 6
    assert reference[0].settings == {"sac.implementation": "torchrl", "sac.optimizer_layout": "separate",
                                     "sac.lean_policy": False}
    cmd = reference[0].command("python", tmp_path, ROOT / "examples")
    assert "sac.lean_policy=false" in cmd and "sac.optimizer_layout=separate" in cmd
    assert len({r.run_id for r in runs}) == 18


def _fake_run(root: Path, method: str, seed: int, final: float, curve: list[tuple[int, float]],
              seconds: float = 60.0) -> None:
    spec = RunSpec(method, POINT_REACH_ID, seed)
    run_dir = root / spec.run_id
    (run_dir / "logs" / "scalars" / "eval").mkdir(parents=True)
    (run_dir / "run.json").write_text(spec.to_json())
    (run_dir / "done.json").write_text(json.dumps({"eval_return": final, "frames": curve[-1][0], "seconds": seconds}))
    (run_dir / "logs" / "scalars" / "eval" / "return.csv").write_text("".join(f"{s},{v}\n" for s, v in curve))


def test_report_tables_match_a_hand_computation(tmp_path):
    ref = reference_returns(POINT_REACH_ID)
    gap = ref.expert_mean - ref.random_mean

    def at(score):  # the return with this normalised score
        return ref.random_mean + score * gap

    _fake_run(tmp_path, "ndi", 0, at(0.8), [(1000, at(0.2)), (2000, at(0.95)), (3000, at(0.8))])
    _fake_run(tmp_path, "ndi", 1, at(1.0), [(1000, at(0.5)), (2000, at(0.7)), (3000, at(1.0))], seconds=180.0)
    _fake_run(tmp_path, "gail", 0, at(0.1), [(1000, at(0.0)), (2000, at(0.1))])
    (tmp_path / "gail/pending").mkdir(parents=True)
    (tmp_path / "gail/pending/run.json").write_text(RunSpec("gail", POINT_REACH_ID, 1).to_json())
    report = write_report(tmp_path, threshold_fraction=0.9).read_text()
    rows = {r["method"]: r for r in csv.DictReader((tmp_path / "table.csv").open())}
    assert float(rows["ndi"]["normalized_score_mean"]) == pytest.approx(0.9, abs=1e-4)
    assert float(rows["ndi"]["return_mean"]) == pytest.approx((at(0.8) + at(1.0)) / 2, abs=1e-3)
    assert rows["ndi"]["steps_to_threshold"] == "2500 (2 of 2)"  # seed 0 at 2000, seed 1 at 3000
    assert rows["gail"]["steps_to_threshold"] == "not reached (0 of 1)" and rows["gail"]["seeds"] == "1"
    assert float(rows["ndi"]["minutes_per_run_median"]) == pytest.approx(2.0)  # median of 1 and 3 minutes
    seeds = {(r["method"], r["seed"]): r for r in csv.DictReader((tmp_path / "seeds.csv").open())}
    assert set(seeds) == {("ndi", "0"), ("ndi", "1"), ("gail", "0")}  # finished runs only
    # seed 0 crossed 0.9 at 2000 and fell below it at 3000; seed 1 crossed at its last evaluation
    assert (seeds["ndi", "0"]["steps to score 0.9"], seeds["ndi", "0"]["held"]) == ("2000", "1 of 2")
    assert (seeds["ndi", "1"]["steps to score 0.9"], seeds["ndi", "1"]["held"]) == ("3000", "1 of 1")
    assert (seeds["gail", "0"]["steps to score 0.9"], seeds["gail", "0"]["held"]) == ("not reached", "")
    assert float(seeds["ndi", "0"]["best return"]) == pytest.approx(at(0.95), abs=0.1)
    assert float(seeds["ndi", "0"]["final return"]) == pytest.approx(at(0.8), abs=0.1)
    assert "seeds.md" in report and "| ndi |" in (tmp_path / "seeds.md").read_text()
    assert "gail/torchrl_ndi-PointReach-v0/default/seed1 (pending)" in report
    assert "3 of 4 runs finished" in report and (tmp_path / "curves_torchrl_ndi-PointReach-v0.png").exists()
    assert len(list(csv.reader((tmp_path / "runs.csv").open()))) == 5
    with pytest.raises(ValueError, match="no run folders"):
        collect_runs(tmp_path / "gail" / "torchrl_ndi-PointReach-v0" / "default" / "seed0" / "logs")


def test_local_runner_skips_done_runs_resumes_and_records_failures(tmp_path):
    spec = SweepSpec(name="t", methods=["bc"], envs=[POINT_REACH_ID], seeds=[0, 1], overrides=BC)
    outcomes = run_sweep(spec, tmp_path, parallel=2, progress=False)
    assert [o.status for o in outcomes] == ["done", "done"]
    first = json.loads((tmp_path / spec.runs()[0].run_id / "done.json").read_text())
    assert torch.isfinite(torch.tensor(first["eval_return"]))
    assert [o.status for o in run_sweep(spec, tmp_path, progress=False)] == ["skipped", "skipped"]
    (tmp_path / spec.runs()[1].run_id / "done.json").unlink()  # as if interrupted before the end
    assert [o.status for o in run_sweep(spec, tmp_path, progress=False)] == ["skipped", "done"]
    assert [o.run_id for o in run_sweep(spec, tmp_path, only=["seed1"], progress=False)] == [spec.runs()[1].run_id]
    with pytest.raises(ValueError, match="No run"):
        run_sweep(spec, tmp_path, only=["Hopper"], progress=False)
    assert [o.status for o in run_sweep(spec, tmp_path, methods=["bc"], envs=[POINT_REACH_ID],
                                        progress=False)] == ["skipped", "skipped"]
    with pytest.raises(ValueError, match=r"methods \['ndi'\] are not in sweep"):
        run_sweep(spec, tmp_path, methods=["ndi"], progress=False)
    broken = SweepSpec(name="t", methods=["bc"], envs=[POINT_REACH_ID], seeds=[0],
                       overrides={**BC, "bc.epochs": "not-a-number"})
    (outcome,) = run_sweep(broken, tmp_path / "broken", progress=False)
    assert outcome.status == "failed"
    failed = json.loads((tmp_path / "broken" / broken.runs()[0].run_id / "failed.json").read_text())
    assert failed["exit_code"] != 0 and failed["stderr_tail"]


@pytest.mark.slow
def test_smoke_tier_runs_every_method_end_to_end(tmp_path):
    """The CI smoke tier: every method on PointReach through the CLI, then its report."""
    assert sweeps_cli(["run", str(ROOT / "benchmarks" / "tiers" / "smoke.yaml"), "--out", str(tmp_path),
                       "--parallel", "2"]) == 0
    records = collect_runs(tmp_path)
    assert len(records) == 10 and all(r.status == "done" for r in records)
    rows = list(csv.DictReader((tmp_path / "table.csv").open()))
    assert sorted(r["method"] for r in rows) == ["bc", "gail", "ndi", "red", "value_dice"]
    assert all(torch.isfinite(torch.tensor(float(r["normalized_score_mean"]))) for r in rows)
    assert (tmp_path / "report.md").exists() and (tmp_path / "curves_torchrl_ndi-PointReach-v0.png").exists()
    # the report command re-reads the sweep's own threshold and name from its sweep.json
    assert sweeps_cli(["report", str(tmp_path), "--out", str(tmp_path / "again")]) == 0
    again = (tmp_path / "again" / "report.md").read_text()
    assert again.startswith("# smoke\n") and "steps to score 0.9" in again


def test_ray_backend_runs_the_same_runs(tmp_path):
    pytest.importorskip("ray")
    import ray

    spec = SweepSpec(name="t", methods=["bc"], envs=[POINT_REACH_ID], seeds=[0, 1], overrides=BC)
    try:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        outcomes = run_sweep(spec, tmp_path, backend="ray", progress=False)
    finally:
        ray.shutdown()
    assert [o.status for o in outcomes] == ["done", "done"]
    shutil.rmtree(tmp_path / spec.runs()[0].run_id)
    assert [o.status for o in run_sweep(spec, tmp_path, progress=False)] == ["done", "skipped"]


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_a_killed_runner_leaves_no_run_behind(tmp_path, sig):
    """Issue 16: ``kill`` or ``kill -9`` of the sweep runner used to leave its run going (ppid 1)."""
    spec = tmp_path / "long.yaml"
    spec.write_text(yaml.safe_dump({
        "name": "long", "methods": ["ndi"], "envs": [POINT_REACH_ID], "seeds": [0],
        "overrides": {"progress": False, "threads": 1, "sac.total_frames": 1_000_000, "density.epochs": 2, "density.min_updates": 0,
                      "density.hidden_sizes": [16, 16], "sac.hidden_sizes": [16, 16], "reward.diagnose": False}}))
    out = tmp_path / "sweep"
    runner = subprocess.Popen([sys.executable, "-m", "torchrl_ndi.sweeps", "run", str(spec), "--out", str(out)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    child = None
    deadline = time.monotonic() + 120
    while child is None and time.monotonic() < deadline:  # the run claims its folder once started
        for lock in out.rglob(".lock"):
            text = lock.read_text().split()
            if len(text) == 2 and text[0] == "pid":
                child = int(text[1])
        time.sleep(0.5)
    assert child is not None, "the run never started"
    runner.send_signal(sig)
    runner.wait(timeout=60)
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline and _alive(child):
        time.sleep(0.2)
    assert not _alive(child), f"run {child} outlived its runner (signal {sig})"


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"  # a zombie has exited
    except FileNotFoundError:
        return False


def test_report_reads_a_hydra_multirun_of_an_example(tmp_path):
    import subprocess
    import sys

    from torchrl_ndi.sweeps.report import collect_runs

    script = Path(__file__).resolve().parents[1] / "examples" / "bc.py"
    subprocess.run([sys.executable, str(script), "-m", "seed=0,1", "bc.epochs=2", "eval.episodes=2", "threads=1",
                    "progress=false", f"hydra.sweep.dir={tmp_path}"], check=True, capture_output=True)
    records = collect_runs(tmp_path)
    assert sorted(r.spec.seed for r in records) == [0, 1]
    assert {(r.spec.method, r.spec.env, r.status) for r in records} == {("bc", "torchrl_ndi/PointReach-v0", "done")}
    assert records[0].spec.settings == {"bc.epochs": "2", "eval.episodes": "2", "threads": "1", "progress": "False"}
    report = write_report(tmp_path).read_text()
    assert "| torchrl_ndi/PointReach-v0 | bc |" in report and "2 of 2 runs finished" in report


def test_lockstep_sweep_trains_a_cells_seeds_in_one_process_and_reports_them_as_runs(tmp_path):
    sac = {"sac.total_frames": 300, "sac.init_random_frames": 100, "sac.frames_per_batch": 50, "eval.interval": 300,
           "sac.hidden_sizes": [16, 16], "sac.batch_size": 32, "eval.episodes": 2, "progress": False, "threads": 1}
    spec = SweepSpec(name="ls", methods=["sac", "bc"], envs=[POINT_REACH_ID], seeds=[0, 1],
                     method_overrides={"sac": sac, "bc": BC}, lockstep=True)
    outcomes = run_sweep(spec, tmp_path, progress=False)
    assert [(o.run_id.split("/")[0], o.status) for o in outcomes] == [("sac", "done")] * 2 + [("bc", "done")] * 2
    cell = tmp_path / "sac" / "torchrl_ndi-PointReach-v0" / "default"
    assert sorted(p.name for p in cell.iterdir()) == ["lockstep_seeds0-1", "seed0", "seed1"]
    done = [json.loads((cell / f"seed{s}" / "done.json").read_text()) for s in (0, 1)]
    assert all(d["frames"] == 300 for d in done)
    assert "train_expert_lockstep.py" in " ".join(done[0]["command"]) and "lockstep.seeds=[0,1]" in done[0]["command"]
    # bc has no lock-step script: its seeds ran one by one
    assert not list((tmp_path / "bc").rglob("lockstep_seeds*"))
    records = [r for r in collect_runs(tmp_path) if r.spec.method == "sac"]
    assert len(records) == 2 and all(r.status == "done" and r.steps == [300] for r in records)
    # a finished seed is skipped; only the seed left to do runs again, alone in its group
    (cell / "seed1" / "done.json").unlink()
    again = run_sweep(spec, tmp_path, methods=["sac"], progress=False)
    assert [o.status for o in again] == ["skipped", "done"]
    assert (cell / "lockstep_seeds1").is_dir()
