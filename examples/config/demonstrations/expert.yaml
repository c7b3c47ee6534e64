# @package demonstrations
# Where the expert demonstrations come from (torchrl_ndi.experts.expert_demonstrations).
#   default: the task's own expert (the shipped, checksum-verified demonstrations; PointReach's
#   analytic expert), or the file given as demonstrations.path=my_demos.pt
#   (torchrl_ndi.data.save_demonstrations). For a Minari dataset: demonstrations=minari.
source: auto            # auto: dataset_id given -> minari, else path given -> file, else expert
path: null
dataset_id: null
reader: auto
num_trajectories: 1     # the paper uses 1, 4, 10, 25; sub-sampled by `seed`
skip_first_steps: null  # drop each demonstration's first steps (leaving the reset state); null: keep all (the paper)
