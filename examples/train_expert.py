"""Train a SAC expert on the true environment reward (the source of the demonstrations).

    python examples/train_expert.py env=hopper threads=1

The best policy by deterministic evaluation return is kept in the run folder as
``best_policy.pt``; re-running the same command resumes from ``checkpoint.pt``, also from a light copy
(``torchrl_ndi.training.pack_run``: no replay buffer, which the restored policy then refills first).
"""
from __future__ import annotations

import logging

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_ndi.envs import make_env
from torchrl_ndi.metrics import TrainingEpisodes
from torchrl_ndi.training import (
    BestPolicyEvaluator,
    Checkpointer,
    finish_run,
    learning_starts,
    make_collector,
    make_run_logger,
    progress_bar,
    ReplayBufferState,
    resume_frames,
    RunRecorder,
    SACAgent,
    start_run,
    UpdateSchedule,
)

log = logging.getLogger("train_expert")


@hydra.main(config_path="config", config_name="train_expert", version_base="1.3")
def main(cfg: DictConfig) -> float:
    # bad settings end here in one line; one writer and one config per run folder; seeds and threads
    run = start_run(OmegaConf.to_container(cfg, resolve=True), run_dir=HydraConfig.get().runtime.output_dir)
    run_dir, device, max_steps = run.dir, run.device, run.max_steps

    # ---- Environments and the SAC agent ---------------------------------------------------
    train_env = make_env(cfg.env.name, device=device, seed=cfg.seed)
    eval_env = make_env(cfg.env.name, device=device, seed=cfg.seed + 10_000)
    agent = SACAgent.from_config(train_env, cfg.sac, device=device)  # actor, Q-networks, loss, optimisers
    actor, loss, sac = agent.actor, agent.loss, agent.updater
    replay_buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(cfg.sac.buffer_size, device=device),
                                           batch_size=cfg.sac.batch_size)

    # ---- Evaluation (the best true return is kept), and resuming ------------------------------
    evaluator = BestPolicyEvaluator(eval_env, actor, episodes=cfg.eval.episodes, max_steps=max_steps,
                                    path=run_dir / "best_policy.pt", select_by="return",
                                    keep_dir=run_dir / "policies" if cfg.eval.keep_policies else None)
    checkpointer = Checkpointer(run_dir / "checkpoint.pt")
    stateful = {"loss": loss, "replay_buffer": ReplayBufferState(replay_buffer, directory=run_dir / "replay_buffer"), "evaluator": evaluator,
                **sac.optimizers()}
    # a light checkpoint (torchrl_ndi.training.pack_run: a run kept in a repository) has no replay buffer
    frames = resume_frames(checkpointer, stateful, resume=cfg.checkpoint.resume, env=train_env, seed=cfg.seed,
                           optional={"replay_buffer"})
    if frames == 0 and cfg.checkpoint.start_from:
        # another folder's light copy: this one starts from its policy, critics and optimisers
        frames = int(Checkpointer(cfg.checkpoint.start_from).restore(stateful, optional={"replay_buffer"})["frames"])
        train_env.set_seed(cfg.seed + frames)
        evaluator.best = -float("inf")  # this run folder has no best_policy.pt yet: the next eval writes one
        log.info("started from the light checkpoint %s at %d frames", cfg.checkpoint.start_from, frames)
    # without its replay buffer, the restored policy refills it before any update
    starts = learning_starts(frames, len(replay_buffer), init_random_frames=cfg.sac.init_random_frames)
    logger = make_run_logger(cfg.logger.backend, run_dir, OmegaConf.to_container(cfg, resolve=True),
                             resume_step=frames or None)  # no step logged twice

    total = cfg.sac.total_frames
    collector = make_collector(train_env, actor, frames_done=frames, total_frames=total,
                               frames_per_batch=cfg.sac.frames_per_batch,
                               init_random_frames=cfg.sac.init_random_frames, device=device,
                               lean_policy=cfg.sac.lean_policy)
    schedule = UpdateSchedule(utd_ratio=cfg.sac.utd_ratio, init_random_frames=starts)
    bar = progress_bar(total=total, initial=frames, desc=f"SAC {cfg.env.name}", disable=not cfg.progress)
    recorder = RunRecorder(evaluator=evaluator, logger=logger, checkpointer=checkpointer, stateful=stateful,
                           eval_interval=cfg.eval.interval, checkpoint_interval=cfg.checkpoint.interval,
                           total_frames=total, frames=frames, bar=bar)

    # ---- SAC on the env reward ------------------------------------------------------------
    episodes = TrainingEpisodes()  # the collected episodes' lengths and env returns (train/episode_*)
    for data in collector:
        replay_buffer.extend(data.reshape(-1))
        frames += data.numel()
        bar.update(data.numel())
        metrics = episodes.update(data)  # the training episodes that ended in this batch
        for _ in range(schedule.updates(frames=frames, new_frames=data.numel())):
            metrics.update({f"train/{k}": v for k, v in sac.step(replay_buffer.sample()).items()})
        recorder.record(frames, data.numel(), metrics)  # evaluate, log and checkpoint when due
        collector.update_policy_weights_()
    bar.close()
    if collector:
        collector.shutdown()
    # the final policy measured as every method's is (a sweep's "sac" oracle reads it)
    finish_run(eval_env, actor, env_id=cfg.env.name, run_dir=run_dir, frames=frames, episodes=cfg.eval.episodes,
               max_steps=max_steps)
    run.folder.release()  # the next writer may take the folder
    return evaluator.best


if __name__ == "__main__":
    main()
