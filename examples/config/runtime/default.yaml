# @package _global_
# Seed, device and threads of one run.
seed: 0
device: cpu             # cpu | cuda
threads: 1              # torch intra-op threads; 0 = torch's default, one per core. 1 because a run
                        # with a thread per core collapses beside any busy process (docs: performance)
progress: true          # tqdm progress bar
hydra:
  job:
    chdir: false
