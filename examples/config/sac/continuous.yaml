# SAC for continuous actions (Haarnoja et al. 2018's settings), shared by ndi_sac, gail_sac, red_sac and
# train_expert. A script's own config sets what differs (train_expert: 10k random frames, 1000 per batch);
# total_frames comes from the env preset (env.frames).
total_frames: ${env.frames}
init_random_frames: 1000
frames_per_batch: 50
utd_ratio: 1.0        # gradient updates per env frame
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
