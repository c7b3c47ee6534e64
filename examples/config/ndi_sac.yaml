# Neural Density Imitation with SAC (Kim et al., NeurIPS 2021). Override any entry on the
# command line, e.g.  python examples/ndi_sac.py density.model=ebm reward.lambda_f=0 seed=3
# A task preset (config group env/) sets the task, its episode limit, budget and intervals:
#   python examples/ndi_sac.py env=hopper            # Hopper-v5, 1000-step episodes, 1M env steps
defaults:
  - env: point_reach
  - demonstrations: expert
  - sac: continuous
  - eval: periodic
  - logger: csv
  - checkpoint: resumable
  - runtime: default
  - _self_

density:
  model: made           # made | ebm
  hidden_sizes: [256, 256]
  num_components: 1     # MADE: Gaussians per conditional
  spectral_norm: true
  epochs: 200           # paper: Adam 1e-4, batch 256, 200 epochs
  min_updates: 800      # at least this many gradient steps: the paper's 200 epochs on one 1000-step demonstration
                        # (4 batches an epoch); a 50-step one (PointReach) is 1 batch an epoch (docs: design)
  batch_size: 256
  lr: 1.0e-4
  validation_fraction: 0.1
  ssm_variant: ssm_vr   # EBM: ssm | ssm_vr
  dsm_noise: null       # EBM: null = the paper's sliced score matching; a number (e.g. 0.3) = denoising score matching
                        # at that noise in expert stds, whose energy is fitted around the expert's pairs too, where
                        # sliced score matching left density peaks off the support (docs: design, "Density peaks")

reward:
  lambda_f: 0.005       # MI reward weight (paper, MuJoCo)
  critic: adaptive      # adaptive: the Gaussian kernel at the NWJ optimum of the policy's recent transitions, no
                        # parameter to choose per task; the tightest bound of its family, so lambda_f has the scale
                        # the paper's weights imply, and at 0.005 it matched the fixed kernel on PointReach, Inverted(Double)
                        # Pendulum and Hopper (docs: design) | fixed: Gaussian kernel of the bandwidth below (the default
                        # until 2026-12-24, a loose bound) | learned: NWJ-trained network
  bandwidth: 1.0        # fixed critic: kernel width in state std-devs
  critic_lr: 3.0e-4     # learned critic
  shape: robust         # robust: -log(1 + softplus(-z)), z = (log q - expert median) / expert spread, sloped
                        # everywhere, in (-13.8, 0]; log: the paper's literal log q, floored (docs: design);
                        # log_standardized: that log q in the expert's spread from its median (same ranking,
                        # rewards of order 1 for the critic where an energy model's log q spans hundreds of nats);
                        # log_soft_floor: log_standardized whose floor is a -log slope (linear above it, sloped below)
  spread_noise: 0.1     # shape=robust|log_standardized|log_soft_floor: the spread is at least the log q drop under this much noise (expert stds),
                        # so a near-deterministic expert does not put every state off its support on the floor
  scale: 1.0            # shape=robust: multiplies the reward; spread: the expert's log q spread (about nats near it)
  floor_quantile: 0.01  # shape=log|log_standardized|log_soft_floor: floor (soft floor: knee) = this quantile of the expert's log q - floor_margin
  floor_margin: 20.0    # shape=log|log_standardized|log_soft_floor: nats below that quantile
  ceiling_quantile: null  # shape=log|log_standardized|log_soft_floor: the reward is capped at that of this quantile of
                          # the expert's log q (e.g. 0.99), so density peaks off the expert's support (an energy
                          # model's unnormalised log q) pay no more than the expert's own pairs; null: unbounded above
  occupancy_entropy: 0.0  # weight (nats against log q's) of the state-occupancy entropy measured by 5-nearest-
                          # neighbour distances among the policy's last 1000 states (0 at the expert's spread);
                          # 0: the paper's SAELBO alone; 1: NDI's objective E[log q] + H(rho) with H measured
  mi_marginals: recent  # recent: the last 1000 transitions written (the current policy); batch: the sampled batch
  mi_standardization: auto  # the MI critic's units: auto (a kernel critic: the policy's own spread; learned: the
                            # expert's) | critic (the expert's, any critic) | marginals (the policy's own)
  absorbing_states: true
  absorbing_reward: off_support  # a fall earns, forever, the lower of: the median reward of expert pairs perturbed
                                 # by 1 expert std (perturbed), and the absorbing_quantile of a uniform random
                                 # policy's rewards (random); floor: the reward's floor (-13.8), whose scale made
                                 # the critic diverge (issue 15, docs: design)
  absorbing_quantile: 0.05      # random/off_support: a fall is worth less than 95 % of a random policy's steps
  absorbing_relative: true      # every reward measured from the fall's (absorbing state worth 0): the same policy,
                                # values shifted by one constant, starting near 0 where a policy falls fast
  diagnose: true        # score expert, perturbed-expert and random pairs first: run folder's reward_diagnostic.md
  cache_density: true   # log q computed once per transition, when it enters the replay buffer

bc_pretrain:            # Table 8: pre-train the actor with BC before phase 2 (paper: 100 epochs for NDI); the
                        # pre-trained actor then collects the sac.init_random_frames warm-up instead of uniform actions
  epochs: 0             # 0 = off
  lr: 1.0e-3

expert_replay:          # acceleration (issue 15): SAC batches with a fixed share of the expert's own transitions,
                        # scored by the same NDI reward (torchrl_ndi.data.ExpertReplayMix); reported as its own row
  fraction: 0.0         # 0 = plain NDI; 0.5 = symmetric sampling as in SQIL and RLPD

logger:
  exp_name: ndi_sac

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/${density.model}_seed${seed}
