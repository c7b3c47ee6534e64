env:
  name: Hopper-v5
  max_episode_steps: 1000
  frames: 1000000
  eval_interval: 10000
  checkpoint_interval: 10000
sac:
  total_frames: 300000
  init_random_frames: 1000
  frames_per_batch: 50
  utd_ratio: 1.0
  batch_size: 256
  buffer_size: 1000000
  gamma: 0.99
  tau: 0.005
  actor_lr: 0.0003
  critic_lr: 0.0003
  alpha_lr: 0.0003
  hidden_sizes:
  - 256
  - 256
  critic_layer_norm: false
  implementation: torchrl
  matmul_dtype: float32
  optimizer_layout: separate
  lean_policy: false
eval:
  interval: 10000
  episodes: 5
  keep_policies: false
logger:
  backend: csv
  log_dir: runs
  exp_name: expert
checkpoint:
  interval: 25000
  resume: true
  allow_config_change: false
  start_from: null
seed: 2
device: cpu
threads: 1
progress: false
