# SAC expert on the true env reward, the source of the shipped demonstrations.
#   python examples/train_expert.py env=hopper          # or env=walker2d, ...
defaults:
  - env: hopper
  - sac: continuous
  - eval: periodic
  - logger: csv
  - checkpoint: resumable
  - runtime: default
  - _self_

sac:                    # Haarnoja et al. (2018): 10k uniform-random frames, then 1000 env steps per collection
  init_random_frames: 10000
  frames_per_batch: 1000

eval:
  keep_policies: false  # true: also write every evaluated policy to policies/policy_<frames>.pt, for
                        # examples/select_expert.py to re-score on held-out episodes

checkpoint:
  start_from: null      # no checkpoint in the run folder: start from this light copy (see
                        # Checkpointer.copy_without; the replay buffer is refilled by the policy)

logger:
  exp_name: expert

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/seed${seed}
