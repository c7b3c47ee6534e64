# Short tier: two MuJoCo tasks, 1 demonstration, every method, 3 seeds, sized for working sessions
# on 2 CPU cores (needs the shipped Hopper-v5 and Walker2d-v5 experts, issue 3).
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/short.yaml --out runs/sweeps/short --parallel 2
# Budget: 2 tasks x 6 method variants x 3 seeds = 36 runs of 25k env steps (~0.9M steps). At the
# ~30-40 env steps/s per job measured in December 2026 with two jobs on 2 cores that is about
# 3.5 hours of wall time, i.e. it resumes across two sessions; ValueDICE's 5 updates per step
# make its runs the slowest.
name: short
methods: [ndi, bc, gail, red, value_dice]
envs: [Hopper-v5, Walker2d-v5]
seeds: [0, 1, 2]
threshold_fraction: 1.0
grid:
  density.model: [made, ebm]
grid_methods:
  density.model: [ndi]
overrides:
  progress: false
  threads: 1
  demonstrations.num_trajectories: 1
  env.max_episode_steps: 1000
  eval.episodes: 5
method_overrides:
  ndi: {sac.total_frames: 25000, sac.init_random_frames: 5000, sac.frames_per_batch: 1000, eval.interval: 5000,
        reward.lambda_f: 0.005}
  gail: {sac.total_frames: 25000, sac.init_random_frames: 5000, sac.frames_per_batch: 1000, eval.interval: 5000}
  red: {sac.total_frames: 25000, sac.init_random_frames: 5000, sac.frames_per_batch: 1000, eval.interval: 5000}
  value_dice: {sac.total_frames: 25000, sac.frames_per_batch: 1000, eval.interval: 5000}
