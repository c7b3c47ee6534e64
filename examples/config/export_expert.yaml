# Turn a train_expert.py run into a shipped expert: policy, demonstrations, manifest.
#   python examples/export_expert.py run_dir=runs/expert/Hopper-v5/seed0
run_dir: ???                 # folder of a train_expert.py run (holds best_policy.pt)
policy_file: best_policy.pt  # in run_dir; selected_policy.pt after examples/select_expert.py
out_root: null               # null = the package's torchrl_ndi/experts/data
num_trajectories: 25         # demonstrations recorded (the paper uses up to 25)
shipped_trajectories: null   # how many go in the file; null = all; the rest are generated on use
max_steps: 1000
demo_seed: 20211206          # trajectory i is recorded with env seed demo_seed + i
demo_exploration: deterministic   # deterministic (mean action) | random (sampled actions)
demo_filter: all             # all: trajectory i is seed demo_seed + i, kept however it ends; full_length: keep
                             # only trajectories of max_steps steps (seeds listed in the manifest's demo_indices)
demo_min_return: null        # also keep only trajectories with at least this return (null: no bound)
max_demo_attempts: 100       # candidates tried before giving up, when filtering (at least num_trajectories)
evaluation_episodes: 10
