# PointReach (the package's 2-D reaching task, analytic expert): 50-step episodes and a budget that
# runs in minutes on one core; the default of every script but train_expert.py.
name: torchrl_ndi/PointReach-v0
max_episode_steps: null     # evaluation episode limit; null: the env's registered one (50 here, 1000 for
                            # MuJoCo when only env.name is overridden: prefer a preset, env=hopper)
frames: 20000               # env steps of a run (sac.total_frames reads it)
eval_interval: 2000         # env steps between evaluations (eval.interval reads it)
checkpoint_interval: 5000   # env steps between checkpoints (checkpoint.interval reads it)
