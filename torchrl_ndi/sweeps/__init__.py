"""Sweeps over methods x tasks x seeds x settings: a runner (local or Ray) and a report of tables and curves."""
from torchrl_ndi.sweeps.runner import RunOutcome, execute_lockstep_group, execute_run, run_sweep
from torchrl_ndi.sweeps.spec import (LOCKSTEP_SCRIPTS, METHOD_SCRIPTS, RunSpec, SweepSpec, default_examples_dir,
                                    setting_folder)

__all__ = ["METHOD_SCRIPTS", "LOCKSTEP_SCRIPTS", "execute_lockstep_group", "RunSpec", "SweepSpec", "default_examples_dir", "RunOutcome", "execute_run", "run_sweep",
           "setting_folder"]
