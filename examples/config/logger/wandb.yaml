# Weights & Biases; set WANDB_MODE=offline where nothing can be reached.
backend: wandb
log_dir: runs
