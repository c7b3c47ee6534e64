# K seeds of ndi_sac.py trained in lock-step, in one process (issue 20):
#   python examples/ndi_sac_lockstep.py env=hopper lockstep.seeds=[0,1,2] threads=2
# Every setting is ndi_sac's; each seed's folder (<model>_seed<N>, beside the group's) is laid out as its own run's.
defaults:
  - ndi_sac
  - _self_

lockstep:
  seeds: [0, 1, 2]      # the seeds trained together; each has its own demonstrations, density, reward, env copy,
                        # actor noise and replay sampling, seeded from its own seed whichever seeds share the process
  seed_dir: ${density.model}_seed{seed}  # each seed's folder, beside the group's: where ndi_sac.py puts its run

hydra:
  run:
    dir: ${logger.log_dir}/${logger.exp_name}/${env.name}/${density.model}_lockstep_seeds${join:${lockstep.seeds}}
