"""Run folders: one writer at a time, never reused under another config; clear restore errors."""
from __future__ import annotations

import json
import signal
import subprocess
import sys

import pytest
import torch

from torchrl_ndi.training import Checkpointer, RunConfigMismatch, RunFolder, RunFolderError

CONFIG = {"reward": {"lambda_f": 0.005}, "density": {"hidden_sizes": [256, 256]},
          "sac": {"total_frames": 1000}, "progress": True}


def test_same_config_resumes_and_volatile_keys_may_change(tmp_path):
    RunFolder.claim(tmp_path, CONFIG).release()
    longer = {**CONFIG, "sac": {"total_frames": 5000}, "progress": False, "threads": 1}
    RunFolder.claim(tmp_path, longer).release()
    stored = json.loads((tmp_path / "run_config.json").read_text())
    assert "sac.total_frames" not in stored["config"] and stored["config"]["reward.lambda_f"] == 0.005


def test_another_config_is_refused_naming_every_differing_key(tmp_path):
    RunFolder.claim(tmp_path, CONFIG).release()
    other = {**CONFIG, "reward": {"lambda_f": 0.5}, "density": {"hidden_sizes": [64, 64]}, "extra": 3}
    with pytest.raises(RunConfigMismatch) as err:
        RunFolder.claim(tmp_path, other)
    msg = str(err.value)
    assert "reward.lambda_f: 0.005 in the folder, now 0.5" in msg
    assert "density.hidden_sizes" in msg and "extra: '<unset>' in the folder, now 3" in msg
    assert "allow_config_change" in msg
    # the refusal released the lock and left the stored config as it was
    RunFolder.claim(tmp_path, CONFIG).release()


def test_an_option_added_later_at_null_is_the_same_run(tmp_path):
    # a run begun before reward.ceiling_quantile / density.dsm_noise existed resumes under code that has them, unset;
    # set to a value they are a change
    RunFolder.claim(tmp_path, CONFIG).release()
    newer = {**CONFIG, "reward": {**CONFIG["reward"], "ceiling_quantile": None}, "density": {**CONFIG["density"], "dsm_noise": None}}
    RunFolder.claim(tmp_path, newer).release()
    with pytest.raises(RunConfigMismatch, match="density.dsm_noise: '<unset>' in the folder, now 0.3"):
        RunFolder.claim(tmp_path, {**newer, "density": {**CONFIG["density"], "dsm_noise": 0.3}})


def test_allowed_change_is_recorded(tmp_path):
    RunFolder.claim(tmp_path, CONFIG).release()
    other = {**CONFIG, "reward": {"lambda_f": 0.5}}
    RunFolder.claim(tmp_path, other, allow_config_change=True).release()
    RunFolder.claim(tmp_path, other).release()  # the new config is now the folder's
    with pytest.raises(RunConfigMismatch):
        RunFolder.claim(tmp_path, CONFIG)


HOLDER = """
import sys, time
from torchrl_ndi.training import RunFolder
run = RunFolder.claim(sys.argv[1], {"a": 1})
print("held", flush=True)
time.sleep(60)
"""


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_second_writer_is_refused_until_the_first_dies(tmp_path, sig):
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(tmp_path)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(RunFolderError, match=f"in use by pid {holder.pid}"):
            RunFolder.claim(tmp_path, {"a": 1})
    finally:
        holder.send_signal(sig)
        holder.wait(timeout=30)
    RunFolder.claim(tmp_path, {"a": 1}).release()  # the OS dropped the lock with the process


def test_restore_errors_name_the_file_and_the_cause(tmp_path):
    ckpt = Checkpointer(tmp_path / "checkpoint.pt")
    ckpt.save({"net": torch.nn.Linear(2, 2)}, frames=1)
    with pytest.raises(ValueError, match=r"checkpoint\.pt does not fit this run's 'net' .*size mismatch"):
        ckpt.restore({"net": torch.nn.Linear(3, 2)})
    data = ckpt.path.read_bytes()
    ckpt.path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"checkpoint\.pt is unreadable .*truncated") as err:
        ckpt.restore({"net": torch.nn.Linear(2, 2)})
    assert "weights_only" not in str(err.value)


def test_csv_logs_are_cut_back_to_the_resume_step(tmp_path):
    from torchrl_ndi.training import cut_csv_logs

    log = tmp_path / "scalars" / "eval" / "return.csv"
    log.parent.mkdir(parents=True)
    log.write_text("100,1.0\n200,2.0\n300,3.0\n")
    assert cut_csv_logs(tmp_path, resume_step=200) == 1
    assert log.read_text() == "100,1.0\n200,2.0\n"
    assert cut_csv_logs(tmp_path, resume_step=200) == 0
    assert cut_csv_logs(tmp_path, resume_step=None) == 2  # from scratch: nothing old stays
    assert log.read_text() == ""


KILLED_WRITER = """
import sys, torch
from torchrl_ndi import atomic_io
real = torch.save
def slow_save(obj, f):
    f.write(b"x" * 1000)
    f.flush()
    print("writing", flush=True)
    import time; time.sleep(60)
torch.save = slow_save
atomic_io.atomic_torch_save({"a": 1}, sys.argv[1])
"""


def test_a_write_killed_midway_leaves_the_old_file_and_its_temporary_is_cleaned(tmp_path):
    from torchrl_ndi.atomic_io import atomic_torch_save

    target = tmp_path / "checkpoint.pt"
    atomic_torch_save({"a": 0}, target)
    writer = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(target)], stdout=subprocess.PIPE, text=True)
    assert writer.stdout.readline().strip() == "writing"
    writer.kill()
    writer.wait(timeout=30)
    assert len(list(tmp_path.glob(".checkpoint.pt.*.tmp"))) == 1  # left behind by kill -9
    assert torch.load(target, weights_only=True) == {"a": 0}  # the old file is intact
    atomic_torch_save({"a": 2}, target)
    assert not list(tmp_path.glob(".checkpoint.pt.*.tmp"))
    assert torch.load(target, weights_only=True) == {"a": 2}


def test_atomic_write_text_refuses_its_arguments_swapped(tmp_path):
    from torchrl_ndi.atomic_io import atomic_write_text

    target = tmp_path / "report.md"
    with pytest.raises(TypeError, match="takes the text first"):
        atomic_write_text(target, "# report\n")
    with pytest.raises(ValueError, match="arguments look swapped"):
        atomic_write_text(str(target), "# report\nline two\n")
    assert not target.exists() and not list(tmp_path.iterdir())  # nothing written either way
    assert atomic_write_text("# report\n", target).read_text() == "# report\n"
