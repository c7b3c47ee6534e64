# @package _global_
# Seed, device and threads of one run.
seed: 0
device: cpu             # cpu | cuda
threads: 0              # torch intra-op threads; 0 = torch's default (1 per core is best beside other jobs)
progress: true          # tqdm progress bar
hydra:
  job:
    chdir: false
