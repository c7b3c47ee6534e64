# InvertedPendulum: a small MuJoCo task with a shipped expert (torchrl_ndi/experts/data/InvertedPendulum-v5,
# return 1000, the episode limit). Its SAC expert first scored 1000 at 25k env steps, so 100k is ample;
# an evaluation every 1k steps resolves the steps to 0.9 of the expert.
name: InvertedPendulum-v5
max_episode_steps: 1000     # evaluation episode limit (Gymnasium's registered one)
frames: 100000              # env steps of a run (sac.total_frames reads it)
eval_interval: 1000         # env steps between evaluations (eval.interval reads it)
checkpoint_interval: 5000   # env steps between checkpoints (checkpoint.interval reads it)
