"""ValueDICE, top to bottom: the same loop as the other scripts, with a saddle-point loss and no reward.

    python examples/value_dice.py                                 # PointReach, 1 demonstration
    python examples/value_dice.py env=hopper sac.total_frames=100000

There is no reward transform and no critic: ``nu(s, a)`` and the actor play the min-max game
of :class:`~torchrl_ndi.objectives.ValueDICELoss` on expert and replay batches. One backward
pass of the summed ``loss_*`` terms gives both players their gradients (the actor's arrive
reversed); each has its own Adam. The behaviour policy is the actor's mode plus Gaussian
noise, as in the public code.
"""
from __future__ import annotations

import logging

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_ndi.agents import (
    Standardizer,
    StateActionMLP,
    make_gaussian_exploration_policy,
    make_sac_actor,
    orthogonal_init_,
)
from torchrl_ndi.envs import make_env
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.metrics import TrainingEpisodes
from torchrl_ndi.objectives import ValueDICELoss
from torchrl_ndi.training import (
    BestPolicyEvaluator,
    Checkpointer,
    finish_run,
    fit_bc,
    make_collector,
    make_run_logger,
    progress_bar,
    ReplayBufferState,
    resume_frames,
    RunRecorder,
    start_run,
    UpdateSchedule,
    ValueDICEUpdater,
)

log = logging.getLogger("value_dice")


@hydra.main(config_path="config", config_name="value_dice", version_base="1.3")
def main(cfg: DictConfig) -> float:
    # bad settings end here in one line; one writer and one config per run folder; seeds and threads
    run = start_run(OmegaConf.to_container(cfg, resolve=True), run_dir=HydraConfig.get().runtime.output_dir)
    run_dir, device, max_steps = run.dir, run.device, run.max_steps
    vd = cfg.value_dice

    # ---- Expert transitions (with next states and terminal flags), in a buffer ---------------
    demos = expert_demonstrations(cfg.env.name, seed=cfg.seed, **cfg.demonstrations).to(device)
    obs_dim, act_dim = demos["observation"].shape[-1], demos["action"].shape[-1]
    expert_keys = ["observation", "action", ("next", "observation"), ("next", "terminated")]
    expert_buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(demos.shape[0], device=device),
                                           batch_size=cfg.sac.batch_size)
    expert_buffer.extend(demos.select(*expert_keys))

    # ---- Environments, the actor (states standardised by the expert's statistics) and nu -----
    train_env = make_env(cfg.env.name, device=device, seed=cfg.seed)
    eval_env = make_env(cfg.env.name, device=device, seed=cfg.seed + 10_000)
    obs_spec, action_spec = train_env.observation_spec["observation"], train_env.action_spec
    actor = make_sac_actor(obs_spec, action_spec, hidden_sizes=tuple(cfg.sac.hidden_sizes), device=device,
                           observation_standardizer=Standardizer.from_data(demos["observation"]))
    nu = StateActionMLP(obs_dim, act_dim, hidden_sizes=tuple(vd.nu_hidden_sizes), output_bias=False,
                        matmul_dtype=vd.nu_matmul_dtype).to(device)
    nu.fit_standardization(demos["observation"], demos["action"], standardize_action=False)
    if vd.orthogonal_init:
        orthogonal_init_(actor)
        orthogonal_init_(nu)
    loss = ValueDICELoss(nu, actor, gamma=cfg.sac.gamma, replay_regularization=vd.replay_regularization,
                         gradient_penalty=vd.gradient_penalty, orthogonal_regularization=vd.orthogonal_regularization,
                         expert_absorbing_transitions=vd.expert_absorbing_transitions,
                         replay_absorbing_transitions=vd.replay_absorbing_transitions)
    updater = ValueDICEUpdater(loss, nu_lr=vd.nu_lr, actor_lr=vd.actor_lr)  # one Adam per player
    behaviour = make_gaussian_exploration_policy(actor, action_spec, sigma=vd.exploration_sigma)
    replay_buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(cfg.sac.buffer_size, device=device),
                                           batch_size=cfg.sac.batch_size)

    # ---- Optional BC pre-training of the actor (Table 8) -------------------------------------
    if cfg.bc_pretrain.epochs > 0 and not (cfg.checkpoint.resume and (run_dir / "checkpoint.pt").exists()):
        fit_bc(actor, demos, epochs=cfg.bc_pretrain.epochs, lr=cfg.bc_pretrain.lr, patience=None,
               seed=cfg.seed, progress=cfg.progress)

    # ---- Evaluation, resuming ------------------------------------------------------------------
    evaluator = BestPolicyEvaluator(eval_env, actor, episodes=cfg.eval.episodes, max_steps=max_steps,
                                    path=run_dir / "best_policy.pt", select_by="return")
    checkpointer = Checkpointer(run_dir / "checkpoint.pt")
    stateful = {"loss": loss, "replay_buffer": ReplayBufferState(replay_buffer, directory=run_dir / "replay_buffer"), **updater.optimizers(),
                "evaluator": evaluator}
    frames = resume_frames(checkpointer, stateful, resume=cfg.checkpoint.resume, env=train_env, seed=cfg.seed)
    logger = make_run_logger(cfg.logger.backend, run_dir, OmegaConf.to_container(cfg, resolve=True),
                             resume_step=frames or None)  # no step logged twice

    total = cfg.sac.total_frames
    collector = make_collector(train_env, behaviour, frames_done=frames, total_frames=total,
                               frames_per_batch=cfg.sac.frames_per_batch,
                               init_random_frames=cfg.sac.init_random_frames, device=device)
    schedule = UpdateSchedule(utd_ratio=cfg.sac.utd_ratio, init_random_frames=cfg.sac.start_updates_frames)
    bar = progress_bar(total=total, initial=frames, desc="ValueDICE", disable=not cfg.progress)
    recorder = RunRecorder(evaluator=evaluator, logger=logger, checkpointer=checkpointer, stateful=stateful,
                           eval_interval=cfg.eval.interval, checkpoint_interval=cfg.checkpoint.interval,
                           total_frames=total, frames=frames, bar=bar)

    # ---- The min-max game on expert and replay batches ----------------------------------------
    episodes = TrainingEpisodes()  # the collected episodes' lengths and env returns (train/episode_*)
    for data in collector:
        replay_buffer.extend(data.reshape(-1))
        frames += data.numel()
        bar.update(data.numel())
        metrics = episodes.update(data)  # the training episodes that ended in this batch
        for _ in range(schedule.updates(frames=frames, new_frames=data.numel())):
            batch = replay_buffer.sample()
            batch["expert"] = expert_buffer.sample()
            out = updater.step(batch)  # one backward of the summed loss_* terms, then both Adam steps
            metrics.update({f"train/{k}": v for k, v in out.items()})  # the last update's values

        recorder.record(frames, data.numel(), metrics)  # evaluate, log and checkpoint when due
        collector.update_policy_weights_()
    bar.close()
    if collector:
        collector.shutdown()

    final = finish_run(eval_env, actor, env_id=cfg.env.name, run_dir=run_dir, frames=frames,
                       episodes=cfg.eval.episodes, max_steps=max_steps)
    run.folder.release()  # the next writer may take the folder
    return final["eval_return"]


if __name__ == "__main__":
    main()
