# A candidate for the reward's defaults on InvertedDoublePendulum-v5 (issue 15), beside the current defaults at the same commit:
# the reward of the best plain-NDI rows on Hopper-v5 (reward.shape=log_soft_floor, reward.ceiling_quantile=0.99,
# reward.occupancy_entropy=1.0), every other setting the library's default; as oracle_point_reach_candidate.yaml,
# with the learner settings, seeds and budget of oracle_inverted_double_pendulum.yaml (whose SAC row is the oracle).
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/oracle_inverted_double_pendulum_candidate.yaml --out /root/sweeps/idp_candidate --parallel 2
#   python -m torchrl_ndi.sweeps report /root/sweeps/idp_candidate --out benchmarks/results/oracle_inverted_double_pendulum_candidate
name: oracle_inverted_double_pendulum_candidate
methods: [ndi]
envs: [InvertedDoublePendulum-v5]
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
  env.max_episode_steps: 1000
  sac.total_frames: 30000
  sac.init_random_frames: 1000
  sac.frames_per_batch: 50
  eval.interval: 1000
  eval.episodes: 5
  checkpoint.interval: 5000
  demonstrations.num_trajectories: 1
  reward.critic: fixed  # the MI critic these runs had (the default until the adaptive critic became it, 2026-12-24)
