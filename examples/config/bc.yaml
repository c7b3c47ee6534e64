# Behavioural cloning baseline (Kim et al., NeurIPS 2021, appendix B).
#   python examples/bc.py env=hopper demonstrations.num_trajectories=1
defaults:
  - env: point_reach
  - demonstrations: expert
  - logger: csv
  - runtime: default
  - _self_

bc:
  loss_function: null     # null = negative log-likelihood of the tanh-Gaussian; mse | l1
  hidden_sizes: [256, 256]
  standardize_observations: true   # "drastically improves performance" (appendix B)
  epochs: 1000            # an upper bound: early stopping on the validation loss ends it
  patience: 20            # epochs without a better validation loss before stopping
  min_updates: 400        # ... but never before this many gradient steps: Table 8's 100 BC epochs on one 1000-step
                          # demonstration. An epoch of a 50-step one is 1 step, and 20 epochs of patience were 20
                          # Adam steps (benchmarks/results/bc_early_stopping.md; docs: design, baselines)
  batch_size: 256
  lr: 1.0e-3
  validation_fraction: 0.1

eval:
  episodes: 10

logger:
  exp_name: bc

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/seed${seed}
