# Smoke tier: every method end to end on PointReach in a few minutes of 2 CPU cores (run in CI by
# tests/test_sweeps.py). It asserts the harness works, not how well the methods do.
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/smoke.yaml --out runs/sweeps/smoke --parallel 2
name: smoke
methods: [ndi, bc, gail, red, value_dice]
envs: [torchrl_ndi/PointReach-v0]
seeds: [0, 1]
threshold_fraction: 0.9
overrides:
  progress: false
  threads: 1
  eval.episodes: 3
method_overrides:
  ndi: {sac.total_frames: 600, sac.init_random_frames: 300, eval.interval: 300, sac.hidden_sizes: [32, 32],
        sac.batch_size: 64, density.epochs: 10, density.min_updates: 0, density.hidden_sizes: [32, 32]}
  bc: {bc.epochs: 30, bc.hidden_sizes: [32, 32]}
  gail: {sac.total_frames: 600, sac.init_random_frames: 300, eval.interval: 300, sac.hidden_sizes: [32, 32],
         sac.batch_size: 64, discriminator.hidden_sizes: [32, 32], discriminator.gradient_penalty: 10}
  red: {sac.total_frames: 600, sac.init_random_frames: 300, eval.interval: 300, sac.hidden_sizes: [32, 32],
        sac.batch_size: 64, red.hidden_sizes: [32, 32], red.epochs: 10}
  value_dice: {sac.total_frames: 600, sac.init_random_frames: 300, sac.start_updates_frames: 200,
               eval.interval: 300, sac.hidden_sizes: [32, 32], value_dice.nu_hidden_sizes: [32, 32],
               sac.batch_size: 64, sac.utd_ratio: 1}
