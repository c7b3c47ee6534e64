"""K seeds of Random Expert Distillation with SAC (``red_sac.py``) trained in lock-step, in one process.

Wang, Ciliberto, Amadori, Demiris, "Random Expert Distillation", ICML 2019 (a baseline of Kim et al., NeurIPS 2021).

    python examples/red_sac_lockstep.py lockstep.seeds=[0,1,2]                    # PointReach
    python examples/red_sac_lockstep.py env=hopper lockstep.seeds=[0,1,2,3,4] threads=2

Each seed is a RED run of its own -- demonstrations, phase-1 predictor, reward, env copy, actor
noise, replay sampling, temperature, evaluation and model selection -- written to the folder its
``red_sac.py`` run would use (``seed<N>``); their SAC networks are stacked and updated in one
batched pass. The group's folder holds the one checkpoint; re-running the command resumes all K.
"""
from __future__ import annotations

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from torchrl_ndi.data import interleave_seeds, make_lockstep_replay_buffer
from torchrl_ndi.envs import make_env
from torchrl_ndi.metrics import TrainingEpisodes
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.training import (
    Checkpointer,
    LockstepRecorder,
    LockstepSACAgent,
    make_lockstep_collector,
    progress_bar,
    red_reward_from_config,
    resume_lockstep_frames,
    seed_evaluators,
    register_lockstep_resolver,
    start_lockstep_run,
    UpdateSchedule,
)
from torchrl_ndi.transforms import PerSeedTransform

register_lockstep_resolver()


@hydra.main(config_path="config", config_name="red_sac_lockstep", version_base="1.3")
def main(cfg: DictConfig) -> list[float]:
    # checked settings; the group's folder and one per seed, each claimed; threads
    run = start_lockstep_run(OmegaConf.to_container(cfg, resolve=True), run_dir=HydraConfig.get().runtime.output_dir,
                             job_name="red_sac", overrides=HydraConfig.get().overrides.task)  # seeds read as red_sac.py runs
    seeds, device, max_steps, k = run.seeds, run.device, run.max_steps, len(run.seeds)

    # ---- Per seed: demonstrations, the phase-1 predictor and the RED reward exp(-sigma ||f_hat - f||^2) --
    demos, predictors, rewards = [], [], []
    for seed in seeds:
        torch.manual_seed(seed)  # as a single run seeds torch first
        seed_demos = expert_demonstrations(cfg.env.name, seed=seed, **cfg.demonstrations).to(device)
        reward, predictor = red_reward_from_config(cfg.red, seed_demos, gamma=cfg.sac.gamma, seed=seed,
                                                   progress=cfg.progress, device=device)
        demos.append(seed_demos)
        predictors.append(predictor)
        rewards.append(reward)

    # ---- K stacked SAC agents, optionally BC-pretrained seed by seed (Table 8) --------------------
    agent = LockstepSACAgent.from_config(make_env(cfg.env.name, device=device), cfg.sac, seeds=seeds, device=device)
    checkpointer = Checkpointer(run.dir / "checkpoint.pt")
    if cfg.bc_pretrain.epochs > 0 and not (cfg.checkpoint.resume and checkpointer.exists()):
        agent.pretrain_bc(demos, epochs=cfg.bc_pretrain.epochs, lr=cfg.bc_pretrain.lr, progress=cfg.progress)

    # ---- One replay buffer, each seed's rows scored by its own RED reward at sample time ----------
    replay_buffer = make_lockstep_replay_buffer(num_seeds=k, capacity=cfg.sac.buffer_size,
                                                batch_size=cfg.sac.batch_size, generators=agent.sampling_generators,
                                                device=device, transform=PerSeedTransform(rewards))

    # ---- Per seed: evaluation with the paper's model selection; one checkpoint for the group ------
    evaluators = seed_evaluators(cfg.env.name, agent, run, episodes=cfg.eval.episodes, select_by="imitation",
                                 imitation_rewards=rewards, device=device)
    stateful = {**agent.checkpoint_objects(replay_buffer, run.dir / "replay_buffer"),
                **{f"predictor_seed{seed}": predictor for seed, predictor in zip(seeds, predictors)},
                **{f"evaluator_seed{seed}": evaluator for seed, evaluator in zip(seeds, evaluators)}}
    frames = resume_lockstep_frames(checkpointer, stateful, resume=cfg.checkpoint.resume)  # per seed

    total = cfg.sac.total_frames
    collector = make_lockstep_collector(cfg.env.name, agent.policy, seeds=seeds, frames_done=frames, total_frames=total,
                                        frames_per_batch=cfg.sac.frames_per_batch, device=device)
    schedule = UpdateSchedule(utd_ratio=cfg.sac.utd_ratio, init_random_frames=cfg.sac.init_random_frames)
    bar = progress_bar(total=total, initial=frames, desc=f"RED-SAC x{k}", disable=not cfg.progress)
    recorder = LockstepRecorder(agent=agent, run=run, evaluators=evaluators, logger_backend=cfg.logger.backend,
                                checkpointer=checkpointer, stateful=stateful, eval_interval=cfg.eval.interval,
                                checkpoint_interval=cfg.checkpoint.interval, total_frames=total, frames=frames)

    # ---- Phase 2: SAC on each seed's RED reward, K seeds per step ----------------------------------
    random_warmup = cfg.bc_pretrain.epochs == 0  # a BC-pretrained actor collects the warm-up itself
    agent.policy.uniform = random_warmup and frames < cfg.sac.init_random_frames
    episodes = TrainingEpisodes()  # each seed's collected episodes: lengths and env returns (train/episode_*)
    for data in collector:  # [K, n]: seed k's transitions in row k
        replay_buffer.extend(interleave_seeds(data, k))
        frames += data.shape[1]
        bar.update(data.shape[1])
        metrics, seed_metrics = {}, episodes.update_rows(data)  # each seed's training episodes that ended
        for _ in range(schedule.updates(frames=frames, new_frames=data.shape[1])):
            batch = replay_buffer.sample().reshape(k, -1)  # each seed's RED reward is computed here
            metrics = agent.updater.step(batch)  # every entry of shape [K]
        if metrics:  # the last update's batch, not one mean per update
            metrics["red_reward"] = batch["next", "reward"].reshape(k, -1).mean(1)
        agent.policy.uniform = random_warmup and frames < cfg.sac.init_random_frames
        recorder.record(frames, data.shape[1], metrics, seed_metrics)  # each seed evaluated and logged when due; a checkpoint
    bar.close()
    if collector:
        collector.shutdown()
    finals = recorder.finish(env_id=cfg.env.name, frames=frames, episodes=cfg.eval.episodes, max_steps=max_steps)
    run.release()
    return [final["eval_return"] for final in finals]


if __name__ == "__main__":
    main()
