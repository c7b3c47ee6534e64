# K seeds of train_expert.py trained in lock-step, in one process (issue 20):
#   python examples/train_expert_lockstep.py env=hopper lockstep.seeds=[0,1,2] threads=2
# Every setting is train_expert's; each seed's folder (seed<N>, beside the group's) is laid out as its own run's.
defaults:
  - train_expert
  - _self_

lockstep:
  seeds: [0, 1, 2]      # the seeds trained together; torch, the env copy, the actor noise and the replay
                        # sampling of each are seeded from its own seed, whichever seeds share the process
  seed_dir: seed{seed}  # each seed's folder, beside the group's: where train_expert.py puts that seed's run

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/lockstep_seeds${join:${lockstep.seeds}}
