# Lock-step seeds against single runs (issue 20: "each seed of a lock-step run learns like a run of its own").
# The same spec runs twice into two folders: one run per seed (the default), and lock-step (each cell's seeds
# in one process), then benchmarks/lockstep_equivalence.py compares them seed set against seed set:
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/lockstep_equivalence.yaml --out /root/sweeps/ls_single --parallel 2
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/lockstep_equivalence.yaml --out /root/sweeps/ls_lockstep --lockstep
#   python benchmarks/lockstep_equivalence.py /root/sweeps/ls_single /root/sweeps/ls_lockstep
# PointReach with the oracle tier's settings (NDI + MADE from 1 demonstration, and SAC on the env reward).
name: lockstep_equivalence
methods: [sac, ndi]
envs: [torchrl_ndi/PointReach-v0]
seeds: [0, 1, 2, 3, 4, 5]
threshold_fraction: 0.9
overrides:
  progress: false
  threads: 1
  env.max_episode_steps: 50
  sac.total_frames: 10000
  sac.init_random_frames: 1000
  sac.frames_per_batch: 50
  eval.interval: 1000
  eval.episodes: 5
  checkpoint.interval: 5000
method_overrides:  # reward.critic: fixed, the MI critic these runs had (the default until the adaptive critic became it, 2026-12-24)
  ndi: {demonstrations.num_trajectories: 1, density.model: made, reward.critic: fixed}
