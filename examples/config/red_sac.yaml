# Random Expert Distillation with SAC (Wang et al. 2019; the paper's baseline, appendix B).
env:
  name: torchrl_ndi/PointReach-v0
  max_episode_steps: null    # evaluation episode limit; null: the env's registered one (50 PointReach, 1000 MuJoCo)

demonstrations:
  path: null
  num_trajectories: 1

red:
  hidden_sizes: [256, 256]
  embedding_dim: 32          # output size of the random target and the predictor
  epochs: 200                # predictor fit on the expert pairs (phase 1, like NDI's density)
  batch_size: 256
  lr: 1.0e-3
  validation_fraction: 0.1
  sigma: null                # null = median heuristic: 1 / median expert error
  absorbing_states: true     # falls are worth the reward's lower bound (0) forever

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
  epochs: 0                  # Table 8: 100 for RED
  lr: 1.0e-3

eval:
  interval: 2000
  episodes: 5

logger:
  backend: csv
  exp_name: red_sac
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
