"""Random Expert Distillation (RED) with SAC, top to bottom: ndi_sac.py with another reward.

Wang, Ciliberto, Amadori, Demiris, "Random Expert Distillation", ICML 2019.

    python examples/red_sac.py                                    # PointReach, 1 demonstration
    python examples/red_sac.py red.sigma=100 bc_pretrain.epochs=100 seed=1

Phase 1 fits a predictor to a frozen random network on the expert's pairs (in place of
NDI's density); phase 2 runs SAC on exp(-sigma ||f_hat - f||^2), computed by a
replay-buffer transform at sample time.
"""
from __future__ import annotations

import logging

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.envs import make_env
from torchrl_ndi.metrics import TrainingEpisodes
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
    red_reward_from_config,
    SACAgent,
    start_run,
    UpdateSchedule,
)

log = logging.getLogger("red_sac")


@hydra.main(config_path="config", config_name="red_sac", version_base="1.3")
def main(cfg: DictConfig) -> float:
    # bad settings end here in one line; one writer and one config per run folder; seeds and threads
    run = start_run(OmegaConf.to_container(cfg, resolve=True), run_dir=HydraConfig.get().runtime.output_dir)
    run_dir, device, max_steps = run.dir, run.device, run.max_steps

    # ---- Expert demonstrations, sub-sampled by seed as in the paper's protocol -------------
    demos = expert_demonstrations(cfg.env.name, seed=cfg.seed, **cfg.demonstrations).to(device)

    # ---- Phase 1: fit the predictor to the frozen random target on expert pairs ------------
    # ---- and the RED reward exp(-sigma ||f_hat - f||^2) (in place of NDI's density reward) ----------
    reward_transform, predictor = red_reward_from_config(cfg.red, demos, gamma=cfg.sac.gamma, seed=cfg.seed,
                                                         progress=cfg.progress, device=device)

    # ---- Environments, SAC agent and its loss ------------------------------------------------
    train_env = make_env(cfg.env.name, device=device, seed=cfg.seed)
    eval_env = make_env(cfg.env.name, device=device, seed=cfg.seed + 10_000)
    agent = SACAgent.from_config(train_env, cfg.sac, device=device)  # actor, Q-networks, loss, optimisers
    actor, loss, sac = agent.actor, agent.loss, agent.updater
    optimizers = sac.optimizers()

    # ---- Optional BC pre-training of the actor (Table 8) -------------------------------------
    if cfg.bc_pretrain.epochs > 0 and not (cfg.checkpoint.resume and (run_dir / "checkpoint.pt").exists()):
        fit_bc(actor, demos, epochs=cfg.bc_pretrain.epochs, lr=cfg.bc_pretrain.lr, patience=None,
               seed=cfg.seed, progress=cfg.progress)

    # ---- Replay buffer: raw transitions in, NDI rewards computed at sample time ------------
    replay_buffer = TensorDictReplayBuffer(
        storage=LazyTensorStorage(cfg.sac.buffer_size, device=device),
        batch_size=cfg.sac.batch_size,
        transform=reward_transform,
    )

    # ---- Evaluation with the paper's model selection, and resuming ---------------------------
    evaluator = BestPolicyEvaluator(eval_env, actor, episodes=cfg.eval.episodes, max_steps=max_steps,
                                    path=run_dir / "best_policy.pt", select_by="imitation",
                                    imitation_reward=reward_transform)  # RED: the highest support reward
    checkpointer = Checkpointer(run_dir / "checkpoint.pt")
    stateful = {"loss": loss, "replay_buffer": ReplayBufferState(replay_buffer, directory=run_dir / "replay_buffer"), "predictor": predictor,
                "evaluator": evaluator, **optimizers}
    frames = resume_frames(checkpointer, stateful, resume=cfg.checkpoint.resume, env=train_env, seed=cfg.seed)
    logger = make_run_logger(cfg.logger.backend, run_dir, OmegaConf.to_container(cfg, resolve=True),
                             resume_step=frames or None)  # no step logged twice

    total = cfg.sac.total_frames
    collector = make_collector(train_env, actor, frames_done=frames, total_frames=total,
                               frames_per_batch=cfg.sac.frames_per_batch,
                               init_random_frames=cfg.sac.init_random_frames, device=device,
                               lean_policy=cfg.sac.lean_policy,
                               random_warmup=cfg.bc_pretrain.epochs == 0)  # a BC-pretrained actor collects it
    schedule = UpdateSchedule(utd_ratio=cfg.sac.utd_ratio, init_random_frames=cfg.sac.init_random_frames)
    bar = progress_bar(total=total, initial=frames, desc="RED-SAC", disable=not cfg.progress)
    recorder = RunRecorder(evaluator=evaluator, logger=logger, checkpointer=checkpointer, stateful=stateful,
                           eval_interval=cfg.eval.interval, checkpoint_interval=cfg.checkpoint.interval,
                           total_frames=total, frames=frames, bar=bar)

    # ---- Phase 2: SAC on the RED reward ----------------------------------------------------------
    episodes = TrainingEpisodes()  # the collected episodes' lengths and env returns (train/episode_*)
    for data in collector:
        replay_buffer.extend(data.reshape(-1))
        frames += data.numel()
        bar.update(data.numel())
        metrics = episodes.update(data)  # the training episodes that ended in this batch
        for _ in range(schedule.updates(frames=frames, new_frames=data.numel())):
            batch = replay_buffer.sample()  # the RED reward is computed here, on the sampled batch
            metrics.update({f"train/{k}": v for k, v in sac.step(batch).items()})
        if "train/loss_actor" in metrics:  # the last update's batch, not one mean per update
            metrics["train/red_reward"] = batch["next", "reward"].mean()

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
