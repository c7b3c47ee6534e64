# Short tier: two MuJoCo tasks, 1 demonstration, every method, 3 seeds, sized for working sessions
# on 2 CPU cores (needs the shipped Hopper-v5 and Walker2d-v5 experts, issue 3).
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/short.yaml --out runs/sweeps/short --parallel 2
# Budget: 2 tasks x 6 method variants x 3 seeds = 36 runs of 25k env steps (~0.9M steps). Measured in
# December 2026 with two 1-thread jobs on the 2 cores (median minutes per run): NDI 4-10, GAIL 7, RED 4.4,
# BC 0.2, ValueDICE 50-53 (five updates per env step, its own loss, not the fast SAC path). The whole tier
# is about 4 hours of wall time, more than one working session: it resumes, skipping finished runs.
name: short
methods: [ndi, bc, gail, red, value_dice]
envs: [Hopper-v5, Walker2d-v5]
seeds: [0, 1, 2]
threshold_fraction: 0.9  # "steps to score 0.9": 90 % of the way from random to the expert (the paper does not define "expert level")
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
