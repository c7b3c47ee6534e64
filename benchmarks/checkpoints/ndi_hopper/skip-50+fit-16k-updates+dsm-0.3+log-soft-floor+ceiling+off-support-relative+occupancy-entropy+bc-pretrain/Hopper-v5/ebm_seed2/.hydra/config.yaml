env:
  name: Hopper-v5
  max_episode_steps: 1000
  frames: 20000
  eval_interval: 2000
  checkpoint_interval: 5000
demonstrations:
  source: auto
  path: null
  dataset_id: null
  reader: auto
  num_trajectories: 1
  skip_first_steps: 50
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
  implementation: fused
  matmul_dtype: float32
  optimizer_layout: joint
  lean_policy: true
eval:
  interval: 10000
  episodes: 5
logger:
  backend: csv
  log_dir: /root/runs/ndi_hopper
  exp_name: skip-50+fit-16k-updates+dsm-0.3+log-soft-floor+ceiling+off-support-relative+occupancy-entropy+bc-pretrain
checkpoint:
  interval: 10000
  resume: true
  allow_config_change: false
seed: 2
device: cpu
threads: 1
progress: false
density:
  model: ebm
  hidden_sizes:
  - 256
  - 256
  num_components: 1
  spectral_norm: true
  epochs: 200
  min_updates: 16000
  batch_size: 256
  lr: 0.0001
  validation_fraction: 0.1
  ssm_variant: ssm_vr
  dsm_noise: 0.3
reward:
  lambda_f: 0.005
  critic: fixed
  bandwidth: 1.0
  critic_lr: 0.0003
  shape: log_soft_floor
  spread_noise: 0.1
  scale: 1.0
  floor_quantile: 0.01
  floor_margin: 20.0
  ceiling_quantile: 0.99
  occupancy_entropy: 1.0
  mi_marginals: recent
  mi_standardization: auto
  absorbing_states: true
  absorbing_reward: off_support
  absorbing_quantile: 0.05
  absorbing_relative: true
  diagnose: true
  cache_density: true
bc_pretrain:
  epochs: 100
  lr: 0.001
expert_replay:
  fraction: 0.0
