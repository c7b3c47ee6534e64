# TensorBoard event files under <run folder>/logs (hyper-parameters flattened into add_hparams).
backend: tensorboard
log_dir: runs
