"""Behavioural cloning (BC) baseline, top to bottom.

    python examples/bc.py                                   # PointReach, 1 demonstration
    python examples/bc.py bc.loss_function=mse seed=2

Fits a tanh-Gaussian policy (2 x 256, observations standardised with the demonstrations'
statistics) to the expert's pairs with TorchRL's BCLoss, stops early on a validation split,
and evaluates the deterministic policy on the true env reward, as every method here is.
"""
from __future__ import annotations

import logging
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from torchrl_ndi.agents import Standardizer, make_sac_actor
from torchrl_ndi.envs import episode_limit, make_env
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.training import check_config, finish_run, fit_bc, make_run_logger, RunFolder

log = logging.getLogger("bc")


@hydra.main(config_path="config", config_name="bc", version_base="1.3")
def main(cfg: DictConfig) -> float:
    check_config(OmegaConf.to_container(cfg, resolve=True), exit_on_error=True)  # bad settings: one line
    max_steps = episode_limit(cfg.env.name, cfg.env.max_episode_steps)  # null: the env's registered limit
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    run_folder = RunFolder.claim(run_dir, OmegaConf.to_container(cfg, resolve=True))  # one writer, one config
    device = torch.device(cfg.device)
    torch.manual_seed(cfg.seed)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)

    # ---- Demonstrations and the policy ---------------------------------------------------
    demos = expert_demonstrations(cfg.env.name, seed=cfg.seed, **cfg.demonstrations).to(device)
    env = make_env(cfg.env.name, device=device, seed=cfg.seed + 10_000)
    standardizer = Standardizer.from_data(demos["observation"]) if cfg.bc.standardize_observations else None
    actor = make_sac_actor(env.observation_spec["observation"], env.action_spec,
                           hidden_sizes=tuple(cfg.bc.hidden_sizes), observation_standardizer=standardizer,
                           device=device)

    # ---- Behavioural cloning with early stopping ---------------------------------------------
    fit = fit_bc(actor, demos, loss_function=cfg.bc.loss_function, epochs=cfg.bc.epochs,
                 batch_size=cfg.bc.batch_size, lr=cfg.bc.lr, validation_fraction=cfg.bc.validation_fraction,
                 patience=cfg.bc.patience, min_updates=cfg.bc.min_updates, seed=cfg.seed, progress=cfg.progress)
    log.info("BC stopped after %d epochs (best %d, validation loss %.4f)", len(fit.train_loss), fit.best_epoch,
             fit.validation_loss[fit.best_epoch] if fit.validation_loss else float("nan"))

    # ---- Evaluation as every method is evaluated (return and imitation KL) -------------------
    final = finish_run(env, actor, env_id=cfg.env.name, run_dir=run_dir, frames=0, episodes=cfg.eval.episodes,
                       max_steps=max_steps, epochs=len(fit.train_loss))
    logger = make_run_logger(cfg.logger.backend, run_dir, OmegaConf.to_container(cfg, resolve=True))
    if logger is not None:
        for epoch, value in enumerate(fit.train_loss):
            logger.log_scalar("train/loss_bc", value, step=epoch)
        for epoch, value in enumerate(fit.validation_loss):
            logger.log_scalar("validation/loss_bc", value, step=epoch)
        logger.log_scalar("eval/return", final["eval_return"], step=len(fit.train_loss))
    run_folder.release()  # the next writer may take the folder
    return final["eval_return"]


if __name__ == "__main__":
    main()
