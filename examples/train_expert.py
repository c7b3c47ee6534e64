"""Train a SAC expert on the true environment reward (the source of the demonstrations).

    python examples/train_expert.py env=hopper threads=1

The best policy by deterministic evaluation return is kept in the run folder as
``best_policy.pt``; re-running the same command resumes from ``checkpoint.pt``.
"""
from __future__ import annotations

import logging
import time
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
from torchrl_ndi.envs import episode_limit, make_env
from torchrl_ndi.training import (
    BestPolicyEvaluator,
    check_config,
    Checkpointer,
    finish_run,
    is_due,
    make_collector,
    make_run_logger,
    progress_bar,
    ReplayBufferState,
    resume_frames,
    RunFolder,
    SACUpdater,
    UpdateSchedule,
)

log = logging.getLogger("train_expert")


@hydra.main(config_path="config", config_name="train_expert", version_base="1.3")
def main(cfg: DictConfig) -> float:
    check_config(OmegaConf.to_container(cfg, resolve=True), exit_on_error=True)  # bad settings: one line
    max_steps = episode_limit(cfg.env.name, cfg.env.max_episode_steps)  # null: the env's registered limit
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    run_folder = RunFolder.claim(run_dir, OmegaConf.to_container(cfg, resolve=True),  # one writer, one config
                                 allow_config_change=cfg.checkpoint.allow_config_change)
    device = torch.device(cfg.device)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)

    # ---- Environments and the SAC agent ---------------------------------------------------
    train_env = make_env(cfg.env.name, device=device, seed=cfg.seed)
    eval_env = make_env(cfg.env.name, device=device, seed=cfg.seed + 10_000)
    obs_spec, action_spec = train_env.observation_spec["observation"], train_env.action_spec
    hidden = tuple(cfg.sac.hidden_sizes)
    actor = make_sac_actor(obs_spec, action_spec, hidden_sizes=hidden, device=device)
    qvalue = make_sac_qvalue(obs_spec, action_spec, hidden_sizes=hidden, layer_norm=cfg.sac.critic_layer_norm,
                             device=device)
    loss, target_updater = make_sac_loss(actor, qvalue, gamma=cfg.sac.gamma, tau=cfg.sac.tau, action_spec=action_spec,
                                         implementation=cfg.sac.implementation, matmul_dtype=cfg.sac.matmul_dtype)
    sac = SACUpdater(loss, target_updater, actor_lr=cfg.sac.actor_lr, critic_lr=cfg.sac.critic_lr,
                     alpha_lr=cfg.sac.alpha_lr,
                     optimizer_layout=cfg.sac.optimizer_layout)
    replay_buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(cfg.sac.buffer_size, device=device),
                                           batch_size=cfg.sac.batch_size)

    # ---- Evaluation (the best true return is kept), and resuming ------------------------------
    evaluator = BestPolicyEvaluator(eval_env, actor, episodes=cfg.eval.episodes, max_steps=max_steps,
                                    path=run_dir / "best_policy.pt", select_by="return",
                                    keep_dir=run_dir / "policies" if cfg.eval.keep_policies else None)
    checkpointer = Checkpointer(run_dir / "checkpoint.pt")
    stateful = {"loss": loss, "replay_buffer": ReplayBufferState(replay_buffer, directory=run_dir / "replay_buffer"), "evaluator": evaluator,
                **sac.optimizers()}
    frames = resume_frames(checkpointer, stateful, resume=cfg.checkpoint.resume, env=train_env, seed=cfg.seed)
    learning_starts = cfg.sac.init_random_frames
    if frames == 0 and cfg.checkpoint.start_from:
        # a light copy carries no replay buffer: the buffer refills from the restored policy
        frames = int(Checkpointer(cfg.checkpoint.start_from).restore(stateful, optional={"replay_buffer"})["frames"])
        train_env.set_seed(cfg.seed + frames)
        learning_starts = frames + cfg.sac.init_random_frames  # refill with the restored policy first
        evaluator.best = -float("inf")  # this run folder has no best_policy.pt yet: the next eval writes one
        log.info("started from the light checkpoint %s at %d frames", cfg.checkpoint.start_from, frames)
    logger = make_run_logger(cfg.logger.backend, run_dir, OmegaConf.to_container(cfg, resolve=True),
                             resume_step=frames or None)  # no step logged twice

    total = cfg.sac.total_frames
    collector = make_collector(train_env, actor, frames_done=frames, total_frames=total,
                               frames_per_batch=cfg.sac.frames_per_batch,
                               init_random_frames=cfg.sac.init_random_frames, device=device,
                               lean_policy=cfg.sac.lean_policy)
    schedule = UpdateSchedule(utd_ratio=cfg.sac.utd_ratio, init_random_frames=learning_starts)
    bar = progress_bar(total=total, initial=frames, desc=f"SAC {cfg.env.name}", disable=not cfg.progress)
    start, start_frames = time.perf_counter(), frames

    # ---- SAC on the env reward ------------------------------------------------------------
    for data in collector:
        replay_buffer.extend(data.reshape(-1))
        frames += data.numel()
        bar.update(data.numel())
        metrics = {}
        for _ in range(schedule.updates(frames=frames, new_frames=data.numel())):
            metrics.update({f"train/{k}": v for k, v in sac.step(replay_buffer.sample()).items()})
        if is_due(frames, cfg.eval.interval, data.numel(), total):
            result, eval_metrics = evaluator.evaluate(frames)
            metrics.update(eval_metrics)
            bar.set_postfix(ret=f"{result.mean_return:.0f}", best=f"{evaluator.best:.0f}")
            log.info("frames %d: eval return %.1f +- %.1f (best %.1f), %.1f fps", frames, result.mean_return,
                     result.std_return, evaluator.best, (frames - start_frames) / (time.perf_counter() - start))
        if logger is not None:
            for name, value in metrics.items():
                logger.log_scalar(name, float(value), step=frames)
        if is_due(frames, cfg.checkpoint.interval, data.numel(), total):
            checkpointer.save(stateful, frames=frames)
        collector.update_policy_weights_()
    bar.close()
    if collector:
        collector.shutdown()
    # the final policy measured as every method's is (a sweep's "sac" oracle reads it)
    finish_run(eval_env, actor, env_id=cfg.env.name, run_dir=run_dir, frames=frames, episodes=cfg.eval.episodes,
               max_steps=max_steps)
    run_folder.release()  # the next writer may take the folder
    return evaluator.best


if __name__ == "__main__":
    main()
