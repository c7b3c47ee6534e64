# Short tier, NDI rows only, re-run with the current defaults (issue 15): the same tasks, demonstrations,
# seeds, budget and evaluation as benchmarks/tiers/short.yaml, but nothing of NDI's reward or SAC settings
# overridden, so the defaults of examples/config/ndi_sac.yaml and sac/continuous.yaml apply (the robust
# density reward, off-support absorbing value, recent MI marginals, float32 matmuls, 1000 random frames,
# 50 frames per batch). The old rows (benchmarks/results/short/) stay beside these for comparison.
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/short_ndi_defaults.yaml --out runs/sweeps/short_ndi --parallel 2
# Budget: 2 tasks x 2 density models x 3 seeds = 12 runs of 25k env steps.
name: short_ndi_defaults
methods: [ndi]
envs: [Hopper-v5, Walker2d-v5]
seeds: [0, 1, 2]
threshold_fraction: 0.9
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
method_overrides:  # reward.critic: fixed, the MI critic these runs had (the default until the adaptive critic became it, 2026-12-24)
  ndi: {sac.total_frames: 25000, eval.interval: 5000, reward.critic: fixed}
