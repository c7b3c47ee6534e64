# Re-score the policies a train_expert.py run kept (eval.keep_policies=true) on held-out episodes
# and write the winner as selected_policy.pt, for export_expert.py policy_file=selected_policy.pt.
#   python examples/select_expert.py run_dir=runs/expert/Ant-v5/seed0
run_dir: ???                   # folder of a train_expert.py run
candidates: policies/policy_*.pt   # glob inside run_dir
min_frames: 0                  # skip policies saved before this many frames
episodes: 20                   # held-out episodes per policy
seed: 424242                   # their env seed: apart from training (seed), its evaluation
                               # (seed + 10000) and the exporter's episodes (demo_seed - 1 = 20211205)
finalists: 0                   # > 0: the best this many go on to a second round on fresh episodes,
finalist_episodes: 50          # this many, with this env seed, and the winner is the best of that
finalist_seed: 434343          # round (a round-one lead that was luck does not carry over)
max_steps: 1000
out: selected_policy.pt        # written inside run_dir, in best_policy.pt's format
threads: 1              # torch intra-op threads; 0 = torch's default, one per core. 1 because a run
                        # with a thread per core collapses beside any busy process (docs: performance)
hydra:
  run:
    dir: ${run_dir}/selection
  job:
    chdir: false
