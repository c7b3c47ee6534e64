"""Neural Density Imitation (NDI) with SAC, top to bottom.

Kim, Jindal, Song, Song, Sui, Ermon, "Imitation with Neural Density Models", NeurIPS 2021.

    python examples/ndi_sac.py                                   # PointReach, MADE, 1 demo
    python examples/ndi_sac.py density.model=ebm reward.lambda_f=0.01 seed=1
    python examples/ndi_sac.py env=hopper sac.total_frames=300000 threads=1   # a task preset
    python examples/ndi_sac.py env=hopper expert_replay.fraction=0.5           # + expert replay

Phase 1 fits a density q(s, a) to the expert's state-action pairs. Phase 2 runs SAC on
the reward log q(s, a) + lambda_f * r_f (the MI term of the SAELBO), computed by
replay-buffer transforms at sample time; SAC's learned temperature supplies the policy
entropy term. Re-running the same command resumes from the run folder's checkpoint.
"""
from __future__ import annotations

import logging

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer

from torchrl_ndi.data import ExpertReplayMix, random_policy_transitions
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.envs import make_env
from torchrl_ndi.metrics import DensitySupportMetrics, TrainingEpisodes
from torchrl_ndi.objectives import NWJCriticLoss
from torchrl_ndi.training import (
    BestPolicyEvaluator,
    Checkpointer,
    finish_run,
    density_from_config,
    diagnose_ndi_reward,
    fit_bc,
    learning_starts,
    make_collector,
    make_run_logger,
    mi_critic_from_config,
    ndi_reward_from_config,
    progress_bar,
    ReplayBufferState,
    resume_frames,
    RunRecorder,
    SACAgent,
    start_run,
    UpdateSchedule,
)

log = logging.getLogger("ndi_sac")


@hydra.main(config_path="config", config_name="ndi_sac", version_base="1.3")
def main(cfg: DictConfig) -> float:
    # bad settings end here in one line; one writer and one config per run folder; seeds and threads
    run = start_run(OmegaConf.to_container(cfg, resolve=True), run_dir=HydraConfig.get().runtime.output_dir)
    run_dir, device, max_steps = run.dir, run.device, run.max_steps

    # ---- Expert demonstrations, sub-sampled by seed as in the paper's protocol -------------
    demos = expert_demonstrations(cfg.env.name, seed=cfg.seed, **cfg.demonstrations).to(device)

    # ---- Phase 1: density estimation (cached in the run folder) ----------------------------
    # MADE with maximum likelihood, or the EBM with sliced score matching (appendix B)
    density = density_from_config(cfg.density, demos, path=run_dir / "density.pt", seed=cfg.seed,
                                  progress=cfg.progress, device=device)

    # ---- The NDI reward: shape(log q) + lambda_f * r_f, with absorbing states ----------------
    critic = mi_critic_from_config(cfg.reward, demos, device=device)  # fixed, adaptive or learned
    # the map log q -> reward, from robust statistics of the expert's own log q ("log": the paper's);
    # a fall's reward also reads a uniform random policy's pairs (where an untrained learner is)
    random_pairs = random_policy_transitions(make_env(cfg.env.name, device=device), max_steps=max_steps, seed=cfg.seed)
    reward_transform, reward_shape = ndi_reward_from_config(cfg.reward, density, critic, demos, gamma=cfg.sac.gamma,
                                                            random_transitions=random_pairs, seed=cfg.seed)
    log.info("density reward: %s", reward_shape)

    # ---- Environments, and a check of the reward before the long run --------------------------
    train_env = make_env(cfg.env.name, device=device, seed=cfg.seed)
    eval_env = make_env(cfg.env.name, device=device, seed=cfg.seed + 10_000)
    if cfg.reward.diagnose and not (run_dir / "reward_diagnostic.md").exists():  # once per run folder
        diagnostic = diagnose_ndi_reward(cfg.reward, reward_transform, reward_shape, demos, train_env,
                                         random_transitions=random_pairs, seed=cfg.seed)
        diagnostic.write(run_dir / "reward_diagnostic.md")
        log.info("reward diagnostic (%s), also in %s:\n%s", "passed" if diagnostic.passed else "FAILED",
                 run_dir / "reward_diagnostic.md", diagnostic.to_markdown())
    agent = SACAgent.from_config(train_env, cfg.sac, device=device)  # actor, Q-networks, loss, optimisers
    actor, loss, sac = agent.actor, agent.loss, agent.updater
    optimizers = sac.optimizers()
    if cfg.reward.critic == "learned":
        mi_loss = NWJCriticLoss(critic)
        optimizers["mi_critic_opt"] = torch.optim.Adam(critic.parameters(), lr=cfg.reward.critic_lr)

    # ---- Optional BC pre-training of the actor (Table 8) -------------------------------------
    if cfg.bc_pretrain.epochs > 0 and not (cfg.checkpoint.resume and (run_dir / "checkpoint.pt").exists()):
        fit_bc(actor, demos, epochs=cfg.bc_pretrain.epochs, lr=cfg.bc_pretrain.lr, patience=None,
               seed=cfg.seed, progress=cfg.progress)

    # ---- Replay buffer: raw transitions in (log q stored beside them), NDI rewards at sample time
    replay_buffer = TensorDictReplayBuffer(
        storage=LazyTensorStorage(cfg.sac.buffer_size, device=device),
        batch_size=cfg.sac.batch_size,
        transform=reward_transform,
    )

    # ---- Optional expert replay: a fixed share of every batch from the demonstrations, scored by the
    # same NDI reward (an acceleration, reported as its own row; 0 = plain NDI)
    sampler = ExpertReplayMix(replay_buffer, demos, fraction=cfg.expert_replay.fraction)

    # ---- Evaluation with the paper's model selection, and resuming ---------------------------
    # every evaluation also logs where the policy sits under the density (density peaks off the support)
    support = DensitySupportMetrics.from_demonstrations(density, demos, shape=reward_shape)
    evaluator = BestPolicyEvaluator(eval_env, actor, episodes=cfg.eval.episodes, max_steps=max_steps,
                                    path=run_dir / "best_policy.pt", select_by="imitation",
                                    imitation_reward=reward_transform, extra_metrics=support)
    checkpointer = Checkpointer(run_dir / "checkpoint.pt")
    stateful = {"loss": loss, "replay_buffer": ReplayBufferState(replay_buffer, directory=run_dir / "replay_buffer"), "critic": critic,
                "evaluator": evaluator, **optimizers}
    # a light checkpoint (torchrl_ndi.training.pack_run: a run kept in a repository) has no replay buffer
    frames = resume_frames(checkpointer, stateful, resume=cfg.checkpoint.resume, env=train_env, seed=cfg.seed,
                           optional={"replay_buffer"})
    # without it, the restored policy refills it before any update
    starts = learning_starts(frames, len(replay_buffer), init_random_frames=cfg.sac.init_random_frames)
    logger = make_run_logger(cfg.logger.backend, run_dir, OmegaConf.to_container(cfg, resolve=True),
                             resume_step=frames or None)  # no step logged twice

    total = cfg.sac.total_frames
    collector = make_collector(train_env, actor, frames_done=frames, total_frames=total,
                               frames_per_batch=cfg.sac.frames_per_batch,
                               init_random_frames=cfg.sac.init_random_frames, device=device,
                               lean_policy=cfg.sac.lean_policy,
                               random_warmup=cfg.bc_pretrain.epochs == 0)  # a BC-pretrained actor collects it
    schedule = UpdateSchedule(utd_ratio=cfg.sac.utd_ratio, init_random_frames=starts)
    bar = progress_bar(total=total, initial=frames, desc="NDI-SAC", disable=not cfg.progress)
    recorder = RunRecorder(evaluator=evaluator, logger=logger, checkpointer=checkpointer, stateful=stateful,
                           eval_interval=cfg.eval.interval, checkpoint_interval=cfg.checkpoint.interval,
                           total_frames=total, frames=frames, bar=bar)

    # ---- Phase 2: SAC on the NDI reward ----------------------------------------------------------
    episodes = TrainingEpisodes()  # the collected episodes' lengths and env returns (train/episode_*)
    for data in collector:
        replay_buffer.extend(data.reshape(-1))
        frames += data.numel()
        bar.update(data.numel())
        metrics = episodes.update(data)  # the training episodes that ended in this batch
        for _ in range(schedule.updates(frames=frames, new_frames=data.numel())):
            batch = sampler.sample()  # the NDI reward is computed here, on the sampled batch
            metrics.update({f"train/{k}": v for k, v in sac.step(batch).items()})
            if cfg.reward.critic == "learned":  # the critic of the policy's own transitions
                mi_td = mi_loss(batch[~batch[sampler.is_expert_key]])
                optimizers["mi_critic_opt"].zero_grad()
                mi_td["loss_critic"].backward()
                optimizers["mi_critic_opt"].step()
                metrics["train/mi_estimate"] = mi_td["mi_estimate"]
        if cfg.reward.critic == "adaptive" and critic.bound is not None:  # NWJ bound of the recent transitions
            metrics["train/mi_estimate"] = critic.bound
        if "train/loss_actor" in metrics:  # the last update's batch, not one mean per update
            metrics["train/ndi_reward"] = batch["next", "reward"].mean()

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
