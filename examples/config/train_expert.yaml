# SAC expert on the true env reward, the source of the shipped demonstrations.
#   python examples/train_expert.py env.name=Hopper-v5 sac.total_frames=1000000
env:
  name: Hopper-v5
  max_episode_steps: null    # evaluation episode limit; null: the env's registered one (50 PointReach, 1000 MuJoCo)

sac:                    # Haarnoja et al. (2018) defaults
  total_frames: 1000000
  init_random_frames: 10000
  frames_per_batch: 1000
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

eval:
  interval: 25000
  episodes: 5
  keep_policies: false  # true: also write every evaluated policy to policies/policy_<frames>.pt, for
                        # examples/select_expert.py to re-score on held-out episodes

logger:
  backend: csv
  exp_name: expert
  log_dir: runs

checkpoint:
  interval: 25000
  resume: true
  allow_config_change: false  # resume a run folder under another config (differences are logged)
  start_from: null      # no checkpoint in the run folder: start from this light copy (see
                        # Checkpointer.copy_without; the replay buffer is refilled by the policy)

seed: 0
device: cpu
threads: 0              # torch intra-op threads; 0 = torch's default
progress: true

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/seed${seed}
  job:
    chdir: false
