# Short tier, NDI rows only, with the adaptive kernel critic, the MI critic's default since 2026-12-24 (issue 15):
# benchmarks/tiers/short_ndi_defaults.yaml (which ran with the fixed kernel, then the default, and pins it) with
# reward.critic=adaptive, every other setting the same, so the two reports set the critics side by side.
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/short_ndi_adaptive_critic.yaml --out /root/sweeps/short_ndi_adaptive --parallel 2
#   python -m torchrl_ndi.sweeps report /root/sweeps/short_ndi_adaptive --out benchmarks/results/short_ndi_adaptive_critic
# Budget: 2 tasks x 2 density models x 3 seeds = 12 runs of 25k env steps.
name: short_ndi_adaptive_critic
methods: [ndi]
envs: [Hopper-v5, Walker2d-v5]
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
  demonstrations.num_trajectories: 1
  env.max_episode_steps: 1000
  eval.episodes: 5
method_overrides:
  ndi: {sac.total_frames: 25000, eval.interval: 5000}
