"""Train a SAC expert on the true environment reward (the source of the demonstrations).

    python examples/train_expert.py env.name=Hopper-v5 sac.total_frames=1000000 threads=1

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
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.record.loggers import get_logger
from tqdm.auto import tqdm

from torchrl_ndi.agents import make_sac_actor, make_sac_loss, make_sac_qvalue
from torchrl_ndi.atomic_io import atomic_torch_save
from torchrl_ndi.envs import make_env
from torchrl_ndi.training import Checkpointer, ReplayBufferState, SACUpdater, evaluate_policy

log = logging.getLogger("train_expert")


@hydra.main(config_path="config", config_name="train_expert", version_base="1.3")
def main(cfg: DictConfig) -> float:
    run_dir = Path(HydraConfig.get().runtime.output_dir)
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
    qvalue = make_sac_qvalue(obs_spec, action_spec, hidden_sizes=hidden, device=device)
    loss, target_updater = make_sac_loss(actor, qvalue, gamma=cfg.sac.gamma, tau=cfg.sac.tau, action_spec=action_spec)
    sac = SACUpdater(loss, target_updater, actor_lr=cfg.sac.actor_lr, critic_lr=cfg.sac.critic_lr,
                     alpha_lr=cfg.sac.alpha_lr)
    replay_buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(cfg.sac.buffer_size, device=device),
                                           batch_size=cfg.sac.batch_size)

    # ---- Resume ---------------------------------------------------------------------------
    checkpointer = Checkpointer(run_dir / "checkpoint.pt")
    stateful = {"loss": loss, "replay_buffer": ReplayBufferState(replay_buffer), **sac.optimizers()}
    frames, best_return = 0, -float("inf")
    if cfg.checkpoint.resume and checkpointer.exists():
        counters = checkpointer.restore(stateful)
        frames, best_return = int(counters["frames"]), float(counters["best_return"])
        train_env.set_seed(cfg.seed + frames)
        log.info("resumed from %s at %d frames", checkpointer.path, frames)
    logger = None
    if cfg.logger.backend:
        logger = get_logger(cfg.logger.backend, logger_name=str(run_dir), experiment_name="logs")
        logger.log_hparams(OmegaConf.to_container(cfg, resolve=True))

    remaining = cfg.sac.total_frames - frames
    collector = Collector(
        train_env, actor, frames_per_batch=cfg.sac.frames_per_batch, total_frames=remaining,
        init_random_frames=max(0, cfg.sac.init_random_frames - frames), device=device,
        auto_register_policy_transforms=False,
    ) if remaining > 0 else []
    bar = tqdm(total=cfg.sac.total_frames, initial=frames, desc=f"SAC {cfg.env.name}", disable=not cfg.progress)
    updates_owed, start, start_frames = 0.0, time.perf_counter(), frames

    # ---- SAC on the env reward ------------------------------------------------------------
    for data in collector:
        replay_buffer.extend(data.reshape(-1))
        frames += data.numel()
        bar.update(data.numel())
        metrics, sac_metrics = {}, None
        if frames >= cfg.sac.init_random_frames:
            updates_owed += data.numel() * cfg.sac.utd_ratio
            while updates_owed >= 1:
                updates_owed -= 1
                sac_metrics = sac.step(replay_buffer.sample())
            if sac_metrics is not None:
                metrics.update({f"train/{k}": v.item() for k, v in sac_metrics.items()})
        if frames % cfg.eval.interval < data.numel() or frames >= cfg.sac.total_frames:
            result = evaluate_policy(eval_env, actor, num_episodes=cfg.eval.episodes,
                                     max_steps=cfg.env.max_episode_steps)
            metrics.update({"eval/return": result.mean_return, "eval/return_std": result.std_return})
            if result.mean_return > best_return:
                best_return = result.mean_return
                atomic_torch_save({"actor": actor.state_dict(), "frames": frames, "eval_return": best_return,
                                   "env_id": cfg.env.name, "hidden_sizes": list(hidden)}, run_dir / "best_policy.pt")
            bar.set_postfix(ret=f"{result.mean_return:.0f}", best=f"{best_return:.0f}")
            log.info("frames %d: eval return %.1f +- %.1f (best %.1f), %.1f fps", frames, result.mean_return,
                     result.std_return, best_return, (frames - start_frames) / (time.perf_counter() - start))
        if logger is not None:
            for name, value in metrics.items():
                logger.log_scalar(name, value, step=frames)
        if frames % cfg.checkpoint.interval < data.numel() or frames >= cfg.sac.total_frames:
            checkpointer.save(stateful, frames=frames, best_return=best_return)
        collector.update_policy_weights_()
    bar.close()
    if remaining > 0:
        collector.shutdown()
    return best_return


if __name__ == "__main__":
    main()
