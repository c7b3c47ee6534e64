# The fast path against the reference path on a short NDI run (issue 6: "learning is not traded for speed").
# Same settings as the short tier's NDI + MADE rows on Hopper-v5 (1 demonstration, 25k env steps, 3 seeds).
# fast: the defaults since 2026-12-13 (FusedSACLoss with bfloat16 matmuls, one Adam, TanhNormalSampler,
# log q cached at write time); fast float32: the same with float32 matmuls; reference: TorchRL's SACLoss with the others switched back. The cached log q is
# the same number as the one computed at sample time (tests/test_fast_path.py), so both keep it on.
#   python -m torchrl_ndi.sweeps run benchmarks/tiers/fast_path_equivalence.yaml --out runs/sweeps/equivalence
# The committed results ran fast float32 for seeds 0-2 only: seeds 3-5 were added with
# --only torchrl and --only matmul_dty-162761c29d (the folder hash of the default fast path).
#   python benchmarks/fast_path_equivalence.py runs/sweeps/equivalence
name: fast_path_equivalence
methods: [ndi]
envs: [Hopper-v5]
seeds: [0, 1, 2, 3, 4, 5]
threshold_fraction: 1.0
grid:
  sac:
    - {implementation: fused, matmul_dtype: auto, optimizer_layout: joint, lean_policy: true}
    - {implementation: fused, matmul_dtype: float32, optimizer_layout: joint, lean_policy: true}
    - {implementation: torchrl, optimizer_layout: separate, lean_policy: false}
overrides:
  progress: false
  threads: 1
  demonstrations.num_trajectories: 1
  env.max_episode_steps: 1000
  eval.episodes: 5
  density.model: made
method_overrides:  # reward.critic: fixed, the MI critic these runs had (the default until the adaptive critic became it, 2026-12-24)
  ndi: {sac.total_frames: 25000, sac.init_random_frames: 5000, sac.frames_per_batch: 1000, eval.interval: 5000,
        reward.lambda_f: 0.005, reward.critic: fixed}
