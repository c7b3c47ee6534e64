# lockstep_equivalence.yaml with 12 seeds (0-11), for the question of session 19: are lock-step seeds a little
# below single runs (PointReach SAC: lower in 6 of 6 seeds, paired p = 0.02)? Run into copies of the 6-seed
# folders, so seeds 0-5 are the runs already made and only 6-11 run (SAC only: --methods sac):
#   cp -r /root/sweeps/ls_single /root/sweeps/ls_single12; cp -r /root/sweeps/ls_lockstep /root/sweeps/ls_lockstep12
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/lockstep_equivalence_12.yaml --out /root/sweeps/ls_single12 --methods sac --parallel 1
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/lockstep_equivalence_12.yaml --out /root/sweeps/ls_lockstep12 --methods sac --lockstep
#   python benchmarks/lockstep_equivalence.py /root/sweeps/ls_single12 /root/sweeps/ls_lockstep12 --out benchmarks/results/lockstep_equivalence_12.md
# PointReach with the oracle tier's settings (NDI + MADE from 1 demonstration, and SAC on the env reward).
name: lockstep_equivalence
methods: [sac, ndi]
envs: [torchrl_ndi/PointReach-v0]
seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]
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
