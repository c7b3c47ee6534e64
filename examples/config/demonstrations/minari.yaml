# @package demonstrations
# A local Minari dataset (torchrl_ndi.data.load_minari_demonstrations); nothing is downloaded:
#   python examples/ndi_sac.py env=hopper demonstrations=minari demonstrations.dataset_id=mujoco/hopper/expert-v0
# One episode is one trajectory. Export the shipped experts with `torchrl-ndi export-minari`.
source: minari
path: null              # the folder holding Minari datasets; null = $MINARI_DATASETS_PATH or ~/.minari/datasets
dataset_id: ???         # e.g. mujoco/hopper/expert-v0
reader: auto            # auto | torchrl (TorchRL's MinariExperienceReplay) | minari (Minari's own API)
num_trajectories: 1     # the paper uses 1, 4, 10, 25; sub-sampled by `seed`
skip_first_steps: null  # drop each demonstration's first steps (leaving the reset state); null: keep all (the paper)
