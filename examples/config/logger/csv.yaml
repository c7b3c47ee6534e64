# One CSV file per scalar under <run folder>/logs/scalars (what the benchmarks and reports read).
backend: csv          # csv | tensorboard | wandb | '' (none); or pick the group: logger=tensorboard
log_dir: runs
