# GAIL with SAC (Ho & Ermon 2016; the paper's baseline, appendix B). Overrides as in ndi_sac.yaml.
defaults:
  - env: point_reach
  - demonstrations: expert
  - sac: continuous
  - eval: periodic
  - logger: csv
  - checkpoint: resumable
  - runtime: default
  - _self_

discriminator:
  hidden_sizes: [256, 256]    # appendix B: two layers of 256
  lr: 3.0e-4
  gradient_penalty: 0.0       # appendix B: no regularisation helped GAIL
  reward_form: gail           # gail: softplus(logit) = -log(1 - D) | logit
  update_every: 1             # discriminator steps every N SAC updates
  absorbing_states: true      # falls are worth the reward's lower bound (0) forever
  stop_on_saturation: false   # appendix B: stop when the discriminator reward saturates ...
  saturation_window: 40       # ... over 40 episodes
  saturation_tolerance: 0.01

bc_pretrain:
  epochs: 0                   # Table 8: 200 for GAIL
  lr: 1.0e-3

logger:
  exp_name: gail_sac

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/seed${seed}
