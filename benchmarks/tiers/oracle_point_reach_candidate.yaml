# A candidate for the reward's defaults on PointReach (issue 15), beside the current defaults at the same
# commit: the reward of the best plain-NDI rows on Hopper-v5 (benchmarks/results/ndi_hopper/:
# reward.shape=log_soft_floor, reward.ceiling_quantile=0.99, reward.occupancy_entropy=1.0), every other
# setting the library's default. Defaults are judged on tasks not tuned for, so a candidate must not lose
# on the small tasks before it can become one. Same learner settings, seeds and budget as
# oracle_point_reach.yaml; the oracle (SAC on the env's own reward, no demonstrations) is that tier's.
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/oracle_point_reach_candidate.yaml --out /root/sweeps/pr_candidate --parallel 1
#   python -m torchrl_ndi.sweeps report /root/sweeps/pr_candidate --out benchmarks/results/oracle_point_reach_candidate
name: oracle_point_reach_candidate
methods: [ndi]
envs: [torchrl_ndi/PointReach-v0]
seeds: [0, 1, 2]
threshold_fraction: 0.9
grid:
  density.model: [made, ebm]
  reward:
    - {occupancy_entropy: 0.0}
    - {shape: log_soft_floor, ceiling_quantile: 0.99, occupancy_entropy: 1.0}
overrides:
  progress: false
  threads: 1
  env.max_episode_steps: 50
  sac.total_frames: 15000
  sac.init_random_frames: 1000
  sac.frames_per_batch: 50
  eval.interval: 1000
  eval.episodes: 5
  demonstrations.num_trajectories: 1
  checkpoint.interval: 5000
  reward.critic: fixed  # the MI critic these runs had (the default until the adaptive critic became it, 2026-12-24)
