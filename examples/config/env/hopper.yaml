# Hopper: the paper's MuJoCo protocol, with the shipped expert (torchrl_ndi/experts/data/Hopper-v5).
# 1M env steps is the usual MuJoCo budget (SAC's paper, SB3's zoo); the paper's Table 9 needs 0.5M-6.8M
# for NDI with 25 demonstrations, so raise env.frames for the longer tasks. An evaluation and a
# checkpoint every 10k steps: 100 points on a 1M-step curve.
name: Hopper-v5
max_episode_steps: 1000     # evaluation episode limit (Gymnasium's registered one)
frames: 1000000             # env steps of a run (sac.total_frames reads it)
eval_interval: 10000        # env steps between evaluations (eval.interval reads it)
checkpoint_interval: 10000  # env steps between checkpoints (checkpoint.interval reads it)
