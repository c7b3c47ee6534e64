# Oracle comparison on a small MuJoCo task (issue 15): SAC on InvertedPendulum-v5's own reward ("sac",
# examples/train_expert.py) against NDI+MADE and NDI+EBM from 1 demonstration of the shipped expert
# (torchrl_ndi/experts/data/InvertedPendulum-v5), with the library's defaults (plain NDI: no expert
# replay, no BC pretraining) and the same learner settings, seeds and budget as the PointReach tier.
# Steps to 0.9 normalised score are in the report.
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/oracle_inverted_pendulum.yaml --out /root/sweeps/oracle_ip --parallel 2
#   python -m torchrl_ndi.sweeps report /root/sweeps/oracle_ip --out benchmarks/results/oracle_inverted_pendulum
name: oracle_inverted_pendulum
methods: [sac, ndi]
envs: [InvertedPendulum-v5]
seeds: [0, 1, 2]
threshold_fraction: 0.9
grid:
  density.model: [made, ebm]
grid_methods:
  density.model: [ndi]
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
method_overrides:  # reward.critic: fixed, the MI critic these runs had (the default until the adaptive critic became it, 2026-12-24)
  ndi: {demonstrations.num_trajectories: 1, reward.critic: fixed}
