# InvertedDoublePendulum: a small MuJoCo task with a shipped expert (torchrl_ndi/experts/data/
# InvertedDoublePendulum-v5, return 9359.7, the most the task gives in 1000 steps). Its SAC expert first
# scored 9359.7 at 20k env steps, so 100k is ample; an evaluation every 1k steps resolves the steps to
# 0.9 of the expert.
name: InvertedDoublePendulum-v5
max_episode_steps: 1000     # evaluation episode limit (Gymnasium's registered one)
frames: 100000              # env steps of a run (sac.total_frames reads it)
eval_interval: 1000         # env steps between evaluations (eval.interval reads it)
checkpoint_interval: 5000   # env steps between checkpoints (checkpoint.interval reads it)
