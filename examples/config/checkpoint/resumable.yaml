# Checkpoint the whole training state every `interval` env frames (env.checkpoint_interval by default) and resume
# from the run folder's checkpoint when the same command runs again.
interval: ${env.checkpoint_interval}
resume: true
allow_config_change: false  # resume a run folder under another config (differences are logged)
