# Room World (appendix C.1, Table 4): rooms visited when maximising policy entropy only
# (reward.lambda_f=0) or the SAELBO (lambda_f > 0), with no env reward.
#   python examples/room_world.py reward.lambda_f=0.01 seed=1
# benchmarks/room_world_table4.py runs the whole table.
env:
  name: torchrl_ndi/RoomWorld-v0   # or torchrl_ndi/RoomWorld-v1, the chain layout (docs: design, Room World)

reward:
  lambda_f: 0.01             # the paper sweeps 0, 0.01, 0.1, 1
  critic: density_ratio      # density_ratio: GaussianKernelCritic.density_ratio_on_grid, r_f charges the
                             # crowding of the recent occupancy relative to a uniform one (so lambda_f
                             # weighs a ratio against the entropy, log 4 at most); unit: the MuJoCo critic
                             # (offset 1, marginals' units), r_f bounded by 2 gamma
  mi_marginals: recent       # recent: the last 1000 transitions written (MIMarginals.RECENT); batch: the rest of
                             # the sampled batch; episodes: SAC batches of batch_episodes whole episodes, each
                             # transition's marginals the rest of its batch (mostly its own episode)
  batch_episodes: 2          # mi_marginals=episodes: whole 100-step episodes per SAC batch (replaces sac.batch_size)
  bandwidth: 0.5             # kernel width: density_ratio in cells per sqrt(2) (0.71 cells, one move);
                             # unit in standard deviations of the marginals
sac:                         # TorchRL's DiscreteSACLoss
  fixed_alpha: 1.0           # entropy weight 1, as in the SAELBO H(pi) + lambda_f (MI term); null = learned
  total_frames: 20000
  init_random_frames: 1000
  frames_per_batch: 100
  utd_ratio: 1.0
  batch_size: 256
  buffer_size: 100000
  gamma: 0.99
  tau: 0.005
  actor_lr: 3.0e-4
  critic_lr: 3.0e-4
  alpha_lr: 3.0e-4
  hidden_sizes: [64, 64]

eval:
  episodes: 20               # stochastic policy: the entropy-maximising policy is the object

logger:
  backend: csv
  exp_name: room_world
  log_dir: runs

seed: 0
device: cpu
threads: 1              # torch intra-op threads; 0 = torch's default, one per core. 1 because a run
                        # with a thread per core collapses beside any busy process (docs: performance)
progress: true

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/lambda${reward.lambda_f}/seed${seed}
  job:
    chdir: false
