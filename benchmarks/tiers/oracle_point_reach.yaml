# Oracle comparison (issue 15): SAC on the env's own reward ("sac", examples/train_expert.py) against
# NDI+MADE and NDI+EBM from 1 demonstration with the library's defaults, same learner settings, seeds
# and budget. Steps to 0.9 normalised score are in the report.
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/oracle_point_reach.yaml --out /root/sweeps/oracle_pr --parallel 1
#   python -m torchrl_ndi.sweeps report /root/sweeps/oracle_pr --out benchmarks/results/oracle_point_reach
name: oracle_point_reach
methods: [sac, ndi]
envs: [torchrl_ndi/PointReach-v0]
seeds: [0, 1, 2]
threshold_fraction: 0.9
grid:
  density.model: [made, ebm]
grid_methods:
  density.model: [ndi]
overrides:
  progress: false
  threads: 1
  env.max_episode_steps: 50
  sac.total_frames: 15000
  sac.init_random_frames: 1000
  sac.frames_per_batch: 50
  eval.interval: 1000
  eval.episodes: 5
method_overrides:  # reward.critic: fixed, the MI critic these runs had (the default until the adaptive critic became it, 2026-12-24)
  sac: {checkpoint.interval: 5000}
  ndi: {demonstrations.num_trajectories: 1, checkpoint.interval: 5000, reward.critic: fixed}
