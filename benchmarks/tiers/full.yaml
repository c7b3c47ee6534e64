# Full tier: the paper's protocol (Table 2 and Table 5 settings, appendix B), 5 tasks x 5 seeds, for a
# GPU machine or a Ray cluster:
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/full.yaml --out runs/sweeps/full \
#       --backend ray --ray-address auto --cpus-per-run 2
# Add device: cuda to the overrides on GPU nodes. Budgets follow the paper's figures of up to a few
# million env steps; ValueDICE keeps its public code's 1e5 steps.
name: full
methods: [ndi, bc, gail, red, value_dice]
envs: [Hopper-v5, HalfCheetah-v5, Walker2d-v5, Ant-v5, Humanoid-v5]
seeds: [0, 1, 2, 3, 4]
threshold_fraction: 1.0
grid:
  demonstrations.num_trajectories: [1, 25]
  density.model: [made, ebm]
grid_methods:
  density.model: [ndi]
overrides:
  progress: false
  env.max_episode_steps: 1000
  eval.episodes: 10
method_overrides:
  ndi: {sac.total_frames: 1000000, sac.init_random_frames: 10000, sac.frames_per_batch: 1000,
        eval.interval: 10000, reward.lambda_f: 0.005}
  gail: {sac.total_frames: 1000000, sac.init_random_frames: 10000, sac.frames_per_batch: 1000,
         eval.interval: 10000, discriminator.stop_on_saturation: true}
  red: {sac.total_frames: 1000000, sac.init_random_frames: 10000, sac.frames_per_batch: 1000, eval.interval: 10000}
  value_dice: {sac.total_frames: 100000, sac.frames_per_batch: 1000, eval.interval: 5000}
