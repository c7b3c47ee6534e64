# No scalar logs (the run folder still holds checkpoints, policies and the script's log file).
backend: ''
log_dir: runs
