"""
Run a small sweep and read its report
=====================================

Comparing imitation methods honestly means the same evaluation, several seeds, and numbers
that say how they were made. :mod:`torchrl_ndi.sweeps` runs methods x tasks x seeds x settings,
one example script per run in its own folder, and turns the folders into tables and curves.

Here: BC and ValueDICE on PointReach from one demonstration, two seeds each, with tiny budgets
so the tutorial runs in about a minute. The same spec scales to the paper's protocol by changing
``envs``, ``seeds`` and the budgets, and to a cluster with ``backend="ray"``.
"""

# %%
# The spec
# --------
# ``methods`` name the example scripts (:data:`~torchrl_ndi.sweeps.METHOD_SCRIPTS`);
# ``overrides`` are Hydra overrides given to every run (budgets, sizes, ``threads=1`` so that
# parallel runs do not fight over cores); ``grid`` would sweep settings such as
# ``demonstrations.num_trajectories`` or ``bc_pretrain.epochs``.
import tempfile
from pathlib import Path

from torchrl_ndi.envs import POINT_REACH_ID
from torchrl_ndi.sweeps import SweepSpec, run_sweep
from torchrl_ndi.sweeps.report import write_report

spec = SweepSpec(
    name="tutorial",
    methods=["bc", "value_dice"],
    envs=[POINT_REACH_ID],
    seeds=[0, 1],
    threshold_fraction=0.5,
    overrides={"progress": False, "threads": 1, "eval.episodes": 3},
    method_overrides={
        "bc": {"bc.epochs": 100, "bc.hidden_sizes": [64, 64]},
        "value_dice": {"sac.total_frames": 1500, "sac.init_random_frames": 500, "sac.start_updates_frames": 500,
                       "eval.interval": 500, "sac.hidden_sizes": [64, 64], "value_dice.nu_hidden_sizes": [64, 64],
                       "sac.batch_size": 128, "sac.utd_ratio": 2},
    },
)
for run in spec.runs():
    print(run.run_id)

# %%
# Running it
# ----------
# Each run is a subprocess of its script, writing its Hydra config, CSV logs, checkpoint and
# final policy to ``<sweep>/<method>/<env>/<setting>/seed<N>/``. Running the same sweep again
# skips finished runs (``done.json``) and resumes unfinished ones from their checkpoints.
sweep_dir = Path(tempfile.mkdtemp()) / "tutorial_sweep"
outcomes = run_sweep(spec, sweep_dir, parallel=2, progress=False)
print([(o.run_id, o.status) for o in outcomes])
print([o.status for o in run_sweep(spec, sweep_dir, progress=False)])  # all skipped now

# %%
# The report
# ----------
# ``write_report`` (or ``python -m torchrl_ndi.sweeps report <sweep>``) writes ``runs.csv``, the
# table as markdown and CSV with returns, normalised scores (from
# :func:`~torchrl_ndi.experts.reference_returns`) and steps to a normalised score, the IQM with a
# stratified-bootstrap CI per method, and one learning-curve PNG per task.
report = write_report(sweep_dir, threshold_fraction=spec.threshold_fraction, title=spec.name)
print(report.read_text())

# %%
# A mean of first crossings hides how each seed got there: ``seeds.md`` (and ``seeds.csv``) has
# one row per run, with its steps to the level, how many evaluations from there on held it, and
# its best and final return.
print((sweep_dir / "seeds.md").read_text())

# %%
# The curves: mean over seeds and a band from the lowest to the highest seed. BC uses no env
# steps, so it is drawn as a level.
import matplotlib.image as mpimg
import matplotlib.pyplot as plt

plt.figure(figsize=(6.4, 4.0))
plt.imshow(mpimg.imread(sweep_dir / "curves_torchrl_ndi-PointReach-v0.png"))
plt.axis("off")
plt.show()
