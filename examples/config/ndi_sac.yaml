# Neural Density Imitation with SAC (Kim et al., NeurIPS 2021). Override any entry on the
# command line, e.g.  python examples/ndi_sac.py density.model=ebm reward.lambda_f=0 seed=3
env:
  name: torchrl_ndi/PointReach-v0   # Gymnasium id: a task with a shipped expert (Hopper-v5, Walker2d-v5, ...)
  max_episode_steps: null    # evaluation episode limit; null: the env's registered one (50 PointReach, 1000 MuJoCo)

demonstrations:
  path: null            # a file from torchrl_ndi.data.save_demonstrations; null = built-in expert
  num_trajectories: 1   # the paper uses 1, 4, 10, 25; sub-sampled by `seed`

density:
  model: made           # made | ebm
  hidden_sizes: [256, 256]
  num_components: 1     # MADE: Gaussians per conditional
  spectral_norm: true
  epochs: 200           # paper: Adam 1e-4, batch 256, 200 epochs
  batch_size: 256
  lr: 1.0e-4
  validation_fraction: 0.1
  ssm_variant: ssm_vr   # EBM: ssm | ssm_vr

reward:
  lambda_f: 0.005       # MI reward weight (paper, MuJoCo)
  critic: fixed         # fixed (Gaussian kernel) | learned (NWJ)
  bandwidth: 1.0        # fixed critic: kernel width in state std-devs
  critic_lr: 3.0e-4     # learned critic
  shape: robust         # robust: -log(1 + softplus(-z)), z = (log q - expert median) / expert spread, sloped
                        # everywhere, in (-13.8, 0]; log: the paper's literal log q, floored (docs: design)
  scale: 1.0            # shape=robust: multiplies the reward; spread: the expert's log q spread (about nats near it)
  floor_quantile: 0.01  # shape=log: floor = this quantile of the expert's log q - floor_margin
  floor_margin: 20.0    # shape=log: nats below that quantile
  mi_marginals: recent  # recent: the last 1000 transitions written (the current policy); batch: the sampled batch
  absorbing_states: true
  absorbing_reward: perturbed  # a fall earns, forever, the median reward of expert pairs perturbed by 1 expert
                               # std (clearly off the support, no clip); floor: the reward's floor (-13.8), whose
                               # scale made the critic diverge (issue 15, docs: design)
  diagnose: true        # score expert, perturbed-expert and random pairs first: run folder's reward_diagnostic.md
  cache_density: true   # log q computed once per transition, when it enters the replay buffer

sac:
  total_frames: 20000
  init_random_frames: 1000
  frames_per_batch: 50
  utd_ratio: 1.0        # gradient updates per env frame
  batch_size: 256
  buffer_size: 1000000
  gamma: 0.99
  tau: 0.005
  actor_lr: 3.0e-4
  critic_lr: 3.0e-4
  alpha_lr: 3.0e-4
  hidden_sizes: [256, 256]
  critic_layer_norm: false  # parameter-free LayerNorm in the Q-networks (curbs over-estimation on fixed data)
  implementation: fused    # fused: FusedSACLoss, SACLoss's losses as one pass of tensor code; torchrl: SACLoss itself
  matmul_dtype: float32    # fused only: float32 (default: bfloat16 slowed Hopper learning, issue 15), bfloat16, auto
  optimizer_layout: joint  # joint: one Adam with three parameter groups; separate: three (runs checkpointed before 2026-12-13)
  lean_policy: true        # collect with TanhNormalSampler (the actor's own draws, less overhead per step)

bc_pretrain:            # Table 8: pre-train the actor with BC before phase 2 (paper: 100 epochs for NDI); the
                        # pre-trained actor then collects the sac.init_random_frames warm-up instead of uniform actions
  epochs: 0             # 0 = off
  lr: 1.0e-3

expert_replay:          # acceleration (issue 15): SAC batches with a fixed share of the expert's own transitions,
                        # scored by the same NDI reward (torchrl_ndi.data.ExpertReplayMix); reported as its own row
  fraction: 0.0         # 0 = plain NDI; 0.5 = symmetric sampling as in SQIL and RLPD

eval:
  interval: 2000        # env frames between evaluations
  episodes: 5

logger:
  backend: csv          # csv | tensorboard | wandb | '' (none)
  exp_name: ndi_sac
  log_dir: runs

checkpoint:
  interval: 5000        # env frames between checkpoints
  resume: true
  allow_config_change: false  # resume a run folder under another config (differences are logged)

seed: 0
device: cpu             # cpu | cuda
threads: 0              # torch intra-op threads; 0 = torch's default (1 per core is best beside other jobs)
progress: true

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/${density.model}_seed${seed}
  job:
    chdir: false
