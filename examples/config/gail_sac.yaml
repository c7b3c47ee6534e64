# GAIL with SAC (Ho & Ermon 2016; the paper's baseline, appendix B). Overrides as in ndi_sac.yaml.
env:
  name: torchrl_ndi/PointReach-v0
  max_episode_steps: null    # evaluation episode limit; null: the env's registered one (50 PointReach, 1000 MuJoCo)

demonstrations:
  path: null
  num_trajectories: 1

discriminator:
  hidden_sizes: [256, 256]    # appendix B: two layers of 256
  lr: 3.0e-4
  gradient_penalty: 0.0       # appendix B: no regularisation helped GAIL
  reward_form: gail           # gail: softplus(logit) = -log(1 - D) | logit
  update_every: 1             # discriminator steps every N SAC updates
  absorbing_states: true      # falls are worth the reward's lower bound (0) forever
  stop_on_saturation: false   # appendix B: stop when the discriminator reward saturates ...
  saturation_window: 40       # ... over 40 episodes
  saturation_tolerance: 0.01

sac:
  total_frames: 20000
  init_random_frames: 1000
  frames_per_batch: 50
  utd_ratio: 1.0
  batch_size: 256
  buffer_size: 1000000
  gamma: 0.99
  tau: 0.005
  actor_lr: 3.0e-4
  critic_lr: 3.0e-4
  alpha_lr: 3.0e-4
  hidden_sizes: [256, 256]
  critic_layer_norm: false  # parameter-free LayerNorm in the Q-networks (curbs over-estimation on fixed data)
  implementation: fused    # fused: FusedSACLoss, SACLoss's losses as one pass of tensor code; torchrl: SACLoss itself
  matmul_dtype: float32    # fused only: float32 (default: bfloat16 slowed Hopper learning, issue 15), bfloat16, auto
  optimizer_layout: joint  # joint: one Adam with three parameter groups; separate: three (runs checkpointed before 2026-12-13)
  lean_policy: true        # collect with TanhNormalSampler (the actor's own draws, less overhead per step)

bc_pretrain:
  epochs: 0                   # Table 8: 200 for GAIL
  lr: 1.0e-3

eval:
  interval: 2000
  episodes: 5

logger:
  backend: csv
  exp_name: gail_sac
  log_dir: runs

checkpoint:
  interval: 5000
  resume: true
  allow_config_change: false  # resume a run folder under another config (differences are logged)

seed: 0
device: cpu
threads: 0              # torch intra-op threads; 0 = torch's default (1 per core is best beside other jobs)
progress: true

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/seed${seed}
  job:
    chdir: false
