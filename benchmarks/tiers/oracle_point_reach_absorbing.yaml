# The oracle comparison's NDI+MADE rows (benchmarks/tiers/oracle_point_reach.yaml) with the perturbed
# absorbing reward, the one setting changed (issue 15: the floor's -13.8 per step after a fall drove the
# Hopper critics' value estimates to +1000..+2000). Same seeds, budget and learner settings; compare
# with benchmarks/results/oracle_point_reach/.
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/oracle_point_reach_absorbing.yaml --out /root/sweeps/oracle_pr_abs
#   python -m torchrl_ndi.sweeps report /root/sweeps/oracle_pr_abs --out benchmarks/results/oracle_point_reach_absorbing
name: oracle_point_reach_absorbing
methods: [ndi]
envs: [torchrl_ndi/PointReach-v0]
seeds: [0, 1, 2]
threshold_fraction: 0.9
grid:
  reward.absorbing_reward: [perturbed]
overrides:
  progress: false
  threads: 1
  env.max_episode_steps: 50
  sac.total_frames: 15000
  sac.init_random_frames: 1000
  sac.frames_per_batch: 50
  eval.interval: 1000
  eval.episodes: 5
  density.model: made
  demonstrations.num_trajectories: 1
  checkpoint.interval: 5000
  reward.critic: fixed  # the MI critic these runs had (the default until the adaptive critic became it, 2026-12-24)
