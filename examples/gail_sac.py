"""GAIL with SAC, top to bottom: the same loop as ndi_sac.py with a learned discriminator reward.

    python examples/gail_sac.py                                   # PointReach, 1 demonstration
    python examples/gail_sac.py discriminator.gradient_penalty=10 seed=1

The replay buffer stores raw transitions; its transform scores every sampled batch with
the *current* discriminator (``softplus(D)`` = ``-log(1 - D)``), so off-policy data is never
rewarded by a stale discriminator. After each SAC update the discriminator takes a step on
an expert batch against the same policy batch.
"""
from __future__ import annotations

import logging

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_ndi.envs import make_env
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.metrics import TrainingEpisodes
from torchrl_ndi.training import (
    BestPolicyEvaluator,
    Checkpointer,
    finish_run,
    fit_bc,
    GAILDiscriminator,
    make_collector,
    make_run_logger,
    progress_bar,
    ReplayBufferState,
    resume_frames,
    RunRecorder,
    SACAgent,
    SaturationStopper,
    start_run,
    UpdateSchedule,
)

log = logging.getLogger("gail_sac")


@hydra.main(config_path="config", config_name="gail_sac", version_base="1.3")
def main(cfg: DictConfig) -> float:
    # bad settings end here in one line; one writer and one config per run folder; seeds and threads
    run = start_run(OmegaConf.to_container(cfg, resolve=True), run_dir=HydraConfig.get().runtime.output_dir)
    run_dir, device, max_steps = run.dir, run.device, run.max_steps

    # ---- Expert demonstrations, in a buffer the discriminator samples from ------------------
    demos = expert_demonstrations(cfg.env.name, seed=cfg.seed, **cfg.demonstrations).to(device)
    expert_buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(demos.shape[0], device=device),
                                           batch_size=cfg.sac.batch_size)
    expert_buffer.extend(demos.select("observation", "action"))

    # ---- The discriminator, its optimiser and its reward (in place of NDI's density reward) ------
    gail = GAILDiscriminator.from_config(cfg.discriminator, demos, gamma=cfg.sac.gamma, device=device)
    disc_reward, reward_transform = gail.reward, gail.transform

    # ---- Environments, SAC agent and its loss (as in ndi_sac.py) -----------------------------
    train_env = make_env(cfg.env.name, device=device, seed=cfg.seed)
    eval_env = make_env(cfg.env.name, device=device, seed=cfg.seed + 10_000)
    agent = SACAgent.from_config(train_env, cfg.sac, device=device)  # actor, Q-networks, loss, optimisers
    actor, loss, sac = agent.actor, agent.loss, agent.updater
    replay_buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(cfg.sac.buffer_size, device=device),
                                           batch_size=cfg.sac.batch_size, transform=reward_transform)
    if cfg.bc_pretrain.epochs > 0 and not (cfg.checkpoint.resume and (run_dir / "checkpoint.pt").exists()):
        fit_bc(actor, demos, epochs=cfg.bc_pretrain.epochs, lr=cfg.bc_pretrain.lr, patience=None,
               seed=cfg.seed, progress=cfg.progress)

    # ---- Evaluation, stopping rule, resuming --------------------------------------------------
    evaluator = BestPolicyEvaluator(eval_env, actor, episodes=cfg.eval.episodes, max_steps=max_steps,
                                    path=run_dir / "best_policy.pt", select_by="return")
    stopper = SaturationStopper(window=cfg.discriminator.saturation_window,
                                tolerance=cfg.discriminator.saturation_tolerance)
    checkpointer = Checkpointer(run_dir / "checkpoint.pt")
    stateful = {"loss": loss, "replay_buffer": ReplayBufferState(replay_buffer, directory=run_dir / "replay_buffer"), "discriminator": gail.network,
                "disc_opt": gail.optimizer, "evaluator": evaluator, "stopper": stopper, **sac.optimizers()}
    frames = resume_frames(checkpointer, stateful, resume=cfg.checkpoint.resume, env=train_env, seed=cfg.seed)
    logger = make_run_logger(cfg.logger.backend, run_dir, OmegaConf.to_container(cfg, resolve=True),
                             resume_step=frames or None)  # no step logged twice

    total = cfg.sac.total_frames
    collector = make_collector(train_env, actor, frames_done=frames, total_frames=total,
                               frames_per_batch=cfg.sac.frames_per_batch,
                               init_random_frames=cfg.sac.init_random_frames, device=device,
                               lean_policy=cfg.sac.lean_policy,
                               random_warmup=cfg.bc_pretrain.epochs == 0)  # a BC-pretrained actor collects it
    collector = collector if not stopper.saturated else []
    schedule = UpdateSchedule(utd_ratio=cfg.sac.utd_ratio, init_random_frames=cfg.sac.init_random_frames)
    bar = progress_bar(total=total, initial=frames, desc="GAIL-SAC", disable=not cfg.progress)
    recorder = RunRecorder(evaluator=evaluator, logger=logger, checkpointer=checkpointer, stateful=stateful,
                           eval_interval=cfg.eval.interval, checkpoint_interval=cfg.checkpoint.interval,
                           total_frames=total, frames=frames, bar=bar)
    updates = 0

    # ---- SAC on the discriminator reward, and discriminator steps ----------------------------
    episodes = TrainingEpisodes()  # the collected episodes' lengths and env returns (train/episode_*)
    for data in collector:
        data = data.reshape(-1)
        replay_buffer.extend(data)
        frames += data.numel()
        bar.update(data.numel())
        metrics = episodes.update(data)  # the training episodes that ended in this batch
        for _ in range(schedule.updates(frames=frames, new_frames=data.numel())):
            batch = replay_buffer.sample()  # scored by the current discriminator
            metrics.update({f"train/{k}": v for k, v in sac.step(batch).items()})
            updates += 1
            if updates % cfg.discriminator.update_every == 0:  # the same policy batch against an expert one
                metrics.update({f"train/{k}": v for k, v in gail.step(batch, expert_buffer.sample()).items()})
        if "train/loss_actor" in metrics:  # the last update's batch, not one mean per update
            metrics["train/gail_reward"] = batch["next", "reward"].mean()
        if cfg.discriminator.stop_on_saturation and frames > cfg.sac.init_random_frames:
            stopper.add_transitions(disc_reward.term(data, data["next"]), data["next", "done"])

        recorder.record(frames, data.numel(), metrics, force=stopper.saturated)  # evaluate, log and checkpoint when due
        collector.update_policy_weights_()
        if stopper.saturated:
            log.info("discriminator reward saturated over %d episodes: stopping at %d frames",
                     cfg.discriminator.saturation_window, frames)
            break
    bar.close()
    if collector:
        collector.shutdown()

    final = finish_run(eval_env, actor, env_id=cfg.env.name, run_dir=run_dir, frames=frames,
                       episodes=cfg.eval.episodes, max_steps=max_steps)
    run.folder.release()  # the next writer may take the folder
    return final["eval_return"]


if __name__ == "__main__":
    main()
