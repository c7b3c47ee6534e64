# K seeds of gail_sac.py trained in lock-step, in one process (issue 20):
#   python examples/gail_sac_lockstep.py env=hopper lockstep.seeds=[0,1,2] threads=2
# Every setting is gail_sac's; each seed's folder (seed<N>, beside the group's) is laid out as its own run's.
defaults:
  - gail_sac
  - _self_

lockstep:
  seeds: [0, 1, 2]      # the seeds trained together; each has its own demonstrations, discriminator, env copy,
                        # actor noise and replay and expert sampling, seeded from its own seed
  seed_dir: seed{seed}  # each seed's folder, beside the group's: where gail_sac.py puts that seed's run

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/lockstep_seeds${join:${lockstep.seeds}}
