# ValueDICE (Kostrikov, Nachum & Tompson, ICLR 2020), the paper's off-policy baseline.
# Defaults follow the public code (google-research/value_dice, train_eval.py flags and
# value_dice.py); each line says where it came from. Overrides as in ndi_sac.yaml, e.g.
#   python examples/value_dice.py env=hopper sac.total_frames=100000
defaults:
  - env: point_reach
  - demonstrations: expert
  - eval: periodic
  - logger: csv
  - checkpoint: resumable
  - runtime: default
  - _self_

value_dice:
  nu_hidden_sizes: [256, 256] # hidden_size=256, two ReLU layers, orthogonal init, no output bias
  nu_lr: 1.0e-3               # --nu_lr
  actor_lr: 1.0e-5            # --actor_lr
  replay_regularization: 0.1  # --replay_regularization
  gradient_penalty: 10.0      # update(..., nu_reg=10.0)
  orthogonal_regularization: 1.0e-4  # keras_utils.orthogonal_regularization(reg_coef=1e-4)
  expert_absorbing_transitions: 1    # data_utils.add_absorbing_states: one per terminal
  replay_absorbing_transitions: 10   # --absorbing_per_episode
  exploration_sigma: 0.1      # mean action + N(0, 0.1), clipped
  orthogonal_init: true       # kernel_initializer='orthogonal' (actor and nu)
  nu_matmul_dtype: float32    # float32 (the reference); bfloat16 or auto: nu's hidden matmuls in bfloat16,
                              # faster on CPUs with native bfloat16 (docs: performance), learning not yet compared

sac:                          # the loop's shared settings (named as in the other scripts)
  total_frames: ${env.frames}  # the env preset's budget; the public code's --max_timesteps is 1e5 for MuJoCo
  init_random_frames: 2000    # --num_random_actions (uniform random actions)
  start_updates_frames: 1000  # --start_training_timesteps (updates start during the random phase)
  frames_per_batch: 50
  utd_ratio: 5.0              # --updates_per_step
  batch_size: 256             # --sample_batch_size
  buffer_size: 1000000
  gamma: 0.99                 # --discount
  hidden_sizes: [256, 256]    # the actor (twin_sac.Actor: two ReLU layers of 256)

bc_pretrain:
  epochs: 0                   # Table 8
  lr: 1.0e-3

eval:                         # interval: the env preset's (--eval_interval is 1000)
  episodes: 5                 # the public code: 10

logger:
  exp_name: value_dice

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/seed${seed}
