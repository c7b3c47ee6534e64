# Behavioural cloning baseline (Kim et al., NeurIPS 2021, appendix B).
#   python examples/bc.py env.name=Hopper-v5 env.max_episode_steps=1000 demonstrations.num_trajectories=1
env:
  name: torchrl_ndi/PointReach-v0
  max_episode_steps: null    # evaluation episode limit; null: the env's registered one (50 PointReach, 1000 MuJoCo)

demonstrations:
  path: null
  num_trajectories: 1

bc:
  loss_function: null     # null = negative log-likelihood of the tanh-Gaussian; mse | l1
  hidden_sizes: [256, 256]
  standardize_observations: true   # "drastically improves performance" (appendix B)
  epochs: 1000            # an upper bound: early stopping on the validation loss ends it
  patience: 20
  batch_size: 256
  lr: 1.0e-3
  validation_fraction: 0.1

eval:
  episodes: 10

logger:
  backend: csv
  exp_name: bc
  log_dir: runs

seed: 0
device: cpu
threads: 0              # torch intra-op threads; 0 = torch's default (1 per core is best beside other jobs)
progress: true

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/seed${seed}
  job:
    chdir: false
