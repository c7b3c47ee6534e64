# K seeds of red_sac.py trained in lock-step, in one process (issue 20):
#   python examples/red_sac_lockstep.py env=hopper lockstep.seeds=[0,1,2] threads=2
# Every setting is red_sac's; each seed's folder (seed<N>, beside the group's) is laid out as its own run's.
defaults:
  - red_sac
  - _self_

lockstep:
  seeds: [0, 1, 2]      # the seeds trained together; each has its own demonstrations, predictor, reward, env copy,
                        # actor noise and replay sampling, seeded from its own seed whichever seeds share the process
  seed_dir: seed{seed}  # each seed's folder, beside the group's: where red_sac.py puts that seed's run

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/lockstep_seeds${join:${lockstep.seeds}}
