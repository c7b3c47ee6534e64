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
import time
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.envs import Compose

from torchrl_ndi.agents import StateActionMLP, make_sac_actor, make_sac_loss, make_sac_qvalue
from torchrl_ndi.envs import episode_limit, make_env
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.objectives import GAILDiscriminatorLoss
from torchrl_ndi.training import (
    BestPolicyEvaluator,
    check_config,
    Checkpointer,
    finish_run,
    fit_bc,
    is_due,
    make_collector,
    make_run_logger,
    progress_bar,
    ReplayBufferState,
    resume_frames,
    RunFolder,
    SACUpdater,
    SaturationStopper,
    UpdateSchedule,
)
from torchrl_ndi.transforms import AbsorbingStateReward, DiscriminatorReward

log = logging.getLogger("gail_sac")


@hydra.main(config_path="config", config_name="gail_sac", version_base="1.3")
def main(cfg: DictConfig) -> float:
    check_config(OmegaConf.to_container(cfg, resolve=True), exit_on_error=True)  # bad settings: one line
    max_steps = episode_limit(cfg.env.name, cfg.env.max_episode_steps)  # null: the env's registered limit
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    run_folder = RunFolder.claim(run_dir, OmegaConf.to_container(cfg, resolve=True),  # one writer, one config
                                 allow_config_change=cfg.checkpoint.allow_config_change)
    device = torch.device(cfg.device)
    torch.manual_seed(cfg.seed)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)

    # ---- Expert demonstrations, in a buffer the discriminator samples from ------------------
    demos = expert_demonstrations(cfg.env.name, num_trajectories=cfg.demonstrations.num_trajectories,
                                  seed=cfg.seed, path=cfg.demonstrations.path).to(device)
    obs_dim, act_dim = demos["observation"].shape[-1], demos["action"].shape[-1]
    expert_buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(demos.shape[0], device=device),
                                           batch_size=cfg.sac.batch_size)
    expert_buffer.extend(demos.select("observation", "action"))

    # ---- The discriminator and its reward (in place of NDI's density reward) ---------------
    discriminator = StateActionMLP(obs_dim, act_dim, hidden_sizes=tuple(cfg.discriminator.hidden_sizes)).to(device)
    discriminator.fit_standardization(demos["observation"], demos["action"])
    disc_loss = GAILDiscriminatorLoss(discriminator, gradient_penalty=cfg.discriminator.gradient_penalty)
    disc_opt = torch.optim.Adam(discriminator.parameters(), lr=cfg.discriminator.lr)
    disc_reward = DiscriminatorReward(discriminator, form=cfg.discriminator.reward_form)
    parts = [disc_reward]
    if cfg.discriminator.absorbing_states:
        parts.append(AbsorbingStateReward(disc_reward.min_reward, gamma=cfg.sac.gamma))
    reward_transform = Compose(*parts)

    # ---- Environments, SAC agent and its loss (as in ndi_sac.py) -----------------------------
    train_env = make_env(cfg.env.name, device=device, seed=cfg.seed)
    eval_env = make_env(cfg.env.name, device=device, seed=cfg.seed + 10_000)
    obs_spec, action_spec = train_env.observation_spec["observation"], train_env.action_spec
    actor = make_sac_actor(obs_spec, action_spec, hidden_sizes=tuple(cfg.sac.hidden_sizes), device=device)
    qvalue = make_sac_qvalue(obs_spec, action_spec, hidden_sizes=tuple(cfg.sac.hidden_sizes),
                             layer_norm=cfg.sac.critic_layer_norm, device=device)
    loss, target_updater = make_sac_loss(actor, qvalue, gamma=cfg.sac.gamma, tau=cfg.sac.tau, action_spec=action_spec,
                                         implementation=cfg.sac.implementation, matmul_dtype=cfg.sac.matmul_dtype)
    sac = SACUpdater(loss, target_updater, actor_lr=cfg.sac.actor_lr, critic_lr=cfg.sac.critic_lr,
                     alpha_lr=cfg.sac.alpha_lr,
                     optimizer_layout=cfg.sac.optimizer_layout)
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
    stateful = {"loss": loss, "replay_buffer": ReplayBufferState(replay_buffer, directory=run_dir / "replay_buffer"), "discriminator": discriminator,
                "disc_opt": disc_opt, "evaluator": evaluator, "stopper": stopper, **sac.optimizers()}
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
    start, start_frames, updates = time.perf_counter(), frames, 0

    # ---- SAC on the discriminator reward, and discriminator steps ----------------------------
    for data in collector:
        data = data.reshape(-1)
        replay_buffer.extend(data)
        frames += data.numel()
        bar.update(data.numel())
        metrics = {}
        for _ in range(schedule.updates(frames=frames, new_frames=data.numel())):
            batch = replay_buffer.sample()  # scored by the current discriminator
            metrics.update({f"train/{k}": v for k, v in sac.step(batch).items()})
            updates += 1
            if updates % cfg.discriminator.update_every == 0:
                batch["expert"] = expert_buffer.sample()
                d_out = disc_loss(batch)
                disc_opt.zero_grad()
                sum(v for k, v in d_out.items() if k.startswith("loss_")).backward()
                disc_opt.step()
                metrics.update({f"train/{k}": v.detach() for k, v in d_out.items()})
        if "train/loss_actor" in metrics:  # the last update's batch, not one mean per update
            metrics["train/gail_reward"] = batch["next", "reward"].mean()
        if cfg.discriminator.stop_on_saturation and frames > cfg.sac.init_random_frames:
            stopper.add_transitions(disc_reward.term(data, data["next"]), data["next", "done"])

        if is_due(frames, cfg.eval.interval, data.numel(), total) or stopper.saturated:
            result, eval_metrics = evaluator.evaluate(frames)
            metrics.update(eval_metrics)
            bar.set_postfix(ret=f"{result.mean_return:.1f}")
            log.info("frames %d: eval return %.2f +- %.2f", frames, result.mean_return, result.std_return)
        if logger is not None:
            metrics["train/fps"] = (frames - start_frames) / (time.perf_counter() - start)
            for name, value in metrics.items():
                logger.log_scalar(name, float(value), step=frames)
        if is_due(frames, cfg.checkpoint.interval, data.numel(), total) or stopper.saturated:
            checkpointer.save(stateful, frames=frames)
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
    run_folder.release()  # the next writer may take the folder
    return final["eval_return"]


if __name__ == "__main__":
    main()
