# Random Expert Distillation with SAC (Wang et al. 2019; the paper's baseline, appendix B).
defaults:
  - env: point_reach
  - demonstrations: expert
  - sac: continuous
  - eval: periodic
  - logger: csv
  - checkpoint: resumable
  - runtime: default
  - _self_

red:
  hidden_sizes: [256, 256]
  embedding_dim: 32          # output size of the random target and the predictor
  epochs: 200                # predictor fit on the expert pairs (phase 1, like NDI's density)
  batch_size: 256
  lr: 1.0e-3
  validation_fraction: 0.1
  sigma: null                # null = median heuristic: 1 / median expert error
  absorbing_states: true     # falls are worth the reward's lower bound (0) forever

bc_pretrain:
  epochs: 0                  # Table 8: 100 for RED
  lr: 1.0e-3

logger:
  exp_name: red_sac

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/seed${seed}
