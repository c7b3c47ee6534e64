# The adaptive kernel critic (reward.critic=adaptive) at the paper's lambda_f = 0.005 on this task (issue 15), plain NDI
# with the library's other defaults, the same seeds and budget as oracle_inverted_pendulum.yaml: whether it could be the
# default critic (at lambda_f = 0.1 it hurts Hopper as in the paper's Table 7, the fixed kernel does not) without
# costing task return. Compare with the default rows (reward.critic=fixed) of the same settings:
# benchmarks/results/oracle_inverted_pendulum_candidate (setting reward.occupancy_entropy=0.0, the default).
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/oracle_inverted_pendulum_adaptive_critic.yaml --out /root/sweeps/inverted_pendulum_adaptive --parallel 1
#   python -m torchrl_ndi.sweeps report /root/sweeps/inverted_pendulum_adaptive --out benchmarks/results/oracle_inverted_pendulum_adaptive_critic
name: oracle_inverted_pendulum_adaptive_critic
methods: [ndi]
envs: [InvertedPendulum-v5]
seeds: [0, 1, 2]
threshold_fraction: 0.9
grid:
  density.model: [made, ebm]
  reward.critic: [adaptive]
grid_methods:
  density.model: [ndi]
  reward.critic: [ndi]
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
method_overrides:
  ndi: {demonstrations.num_trajectories: 1}
