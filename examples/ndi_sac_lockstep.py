"""K seeds of Neural Density Imitation (``ndi_sac.py``) trained in lock-step, in one process.

Kim, Jindal, Song, Song, Sui, Ermon, "Imitation with Neural Density Models", NeurIPS 2021.

    python examples/ndi_sac_lockstep.py lockstep.seeds=[0,1,2]                    # PointReach, MADE
    python examples/ndi_sac_lockstep.py env=hopper density.model=ebm lockstep.seeds=[0,1,2,3,4] threads=2
    python examples/ndi_sac_lockstep.py env=hopper expert_replay.fraction=0.5 lockstep.seeds=[0,1,2]  # + expert replay

Each seed is an NDI run of its own -- its demonstrations, phase-1 density, reward (shape,
absorbing reward, MI marginals from its own policy's transitions), env copy, actor noise,
replay sampling, temperature, evaluation and model selection -- written to the folder its
``ndi_sac.py`` run would use (``<model>_seed<N>``). What the seeds share is the computation:
their SAC networks are stacked along a leading seed dimension and updated in one batched pass.
The group's folder holds the one checkpoint; re-running the same command resumes all K.
"""
from __future__ import annotations

import logging

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from torchrl_ndi.data import (
    interleave_seeds,
    LockstepExpertReplayMix,
    make_lockstep_replay_buffer,
    random_policy_transitions,
)
from torchrl_ndi.envs import make_env
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.metrics import DensitySupportMetrics, TrainingEpisodes
from torchrl_ndi.training import (
    Checkpointer,
    density_from_config,
    diagnose_ndi_reward,
    LockstepRecorder,
    LockstepSACAgent,
    make_lockstep_collector,
    mi_critic_from_config,
    ndi_reward_from_config,
    progress_bar,
    learning_starts,
    resume_lockstep_frames,
    seed_evaluators,
    register_lockstep_resolver,
    start_lockstep_run,
    UpdateSchedule,
)
from torchrl_ndi.transforms import PerSeedTransform

log = logging.getLogger("ndi_sac_lockstep")
register_lockstep_resolver()


@hydra.main(config_path="config", config_name="ndi_sac_lockstep", version_base="1.3")
def main(cfg: DictConfig) -> list[float]:
    # checked settings; the group's folder and one per seed, each claimed; threads
    run = start_lockstep_run(OmegaConf.to_container(cfg, resolve=True), run_dir=HydraConfig.get().runtime.output_dir,
                             job_name="ndi_sac", overrides=HydraConfig.get().overrides.task)  # seeds read as ndi_sac.py runs
    seeds, device, max_steps, k = run.seeds, run.device, run.max_steps, len(run.seeds)
    if cfg.reward.critic == "learned":
        raise SystemExit("error: reward.critic=learned is not supported in lock-step yet; run its seeds with ndi_sac.py.")

    # ---- Per seed: demonstrations, phase 1 (the density, kept in the seed's folder) and its reward --
    demos, critics, rewards, supports = [], [], [], []
    for seed, folder in zip(seeds, run.seed_dirs):
        torch.manual_seed(seed)  # as a single run seeds torch first
        seed_demos = expert_demonstrations(cfg.env.name, seed=seed, **cfg.demonstrations).to(device)
        density = density_from_config(cfg.density, seed_demos, path=folder / "density.pt", seed=seed,
                                      progress=cfg.progress, device=device)
        critic = mi_critic_from_config(cfg.reward, seed_demos, device=device)
        random_pairs = random_policy_transitions(make_env(cfg.env.name, device=device), max_steps=max_steps, seed=seed)
        reward, shape = ndi_reward_from_config(cfg.reward, density, critic, seed_demos, gamma=cfg.sac.gamma,
                                               random_transitions=random_pairs, seed=seed)
        log.info("seed %d density reward: %s", seed, shape)
        if cfg.reward.diagnose and not (folder / "reward_diagnostic.md").exists():  # once per seed's folder
            diagnostic = diagnose_ndi_reward(cfg.reward, reward, shape, seed_demos,
                                             make_env(cfg.env.name, device=device, seed=seed),
                                             random_transitions=random_pairs, seed=seed)
            diagnostic.write(folder / "reward_diagnostic.md")
            log.info("seed %d reward diagnostic: %s", seed, "passed" if diagnostic.passed else "FAILED")
        demos.append(seed_demos)
        critics.append(critic)
        rewards.append(reward)
        supports.append(DensitySupportMetrics.from_demonstrations(density, seed_demos, shape=shape))  # as ndi_sac.py

    # ---- K stacked SAC agents, optionally BC-pretrained seed by seed (Table 8) --------------------
    agent = LockstepSACAgent.from_config(make_env(cfg.env.name, device=device), cfg.sac, seeds=seeds, device=device)
    checkpointer = Checkpointer(run.dir / "checkpoint.pt")
    if cfg.bc_pretrain.epochs > 0 and not (cfg.checkpoint.resume and checkpointer.exists()):
        agent.pretrain_bc(demos, epochs=cfg.bc_pretrain.epochs, lr=cfg.bc_pretrain.lr, progress=cfg.progress)

    # ---- One replay buffer, each seed's rows scored by its own NDI reward at sample time ----------
    replay_buffer = make_lockstep_replay_buffer(num_seeds=k, capacity=cfg.sac.buffer_size,
                                                batch_size=cfg.sac.batch_size, generators=agent.sampling_generators,
                                                device=device, transform=PerSeedTransform(rewards))
    # optional expert replay: a fixed share of each seed's batch from its own demonstrations, scored by its
    # own NDI reward (an acceleration, reported as its own row; 0 = plain NDI)
    sampler = LockstepExpertReplayMix(replay_buffer, demos, fraction=cfg.expert_replay.fraction)

    # ---- Per seed: evaluation with the paper's model selection; one checkpoint for the group ------
    evaluators = seed_evaluators(cfg.env.name, agent, run, episodes=cfg.eval.episodes, select_by="imitation",
                                 imitation_rewards=rewards, extra_metrics=supports, device=device)
    stateful = {**agent.checkpoint_objects(replay_buffer, run.dir / "replay_buffer"),
                **{f"critic_seed{seed}": critic for seed, critic in zip(seeds, critics)},
                **{f"evaluator_seed{seed}": evaluator for seed, evaluator in zip(seeds, evaluators)}}
    # a light checkpoint (torchrl_ndi.training.pack_run with the seeds' folders as members) has no replay buffer
    frames = resume_lockstep_frames(checkpointer, stateful, resume=cfg.checkpoint.resume,
                                    optional={"replay_buffer"})  # per seed
    # without it, the restored policies refill it before any update
    starts = learning_starts(frames, len(replay_buffer), init_random_frames=cfg.sac.init_random_frames)

    total = cfg.sac.total_frames
    collector = make_lockstep_collector(cfg.env.name, agent.policy, seeds=seeds, frames_done=frames, total_frames=total,
                                        frames_per_batch=cfg.sac.frames_per_batch, device=device)
    schedule = UpdateSchedule(utd_ratio=cfg.sac.utd_ratio, init_random_frames=starts)
    bar = progress_bar(total=total, initial=frames, desc=f"NDI-SAC x{k}", disable=not cfg.progress)
    recorder = LockstepRecorder(agent=agent, run=run, evaluators=evaluators, logger_backend=cfg.logger.backend,
                                checkpointer=checkpointer, stateful=stateful, eval_interval=cfg.eval.interval,
                                checkpoint_interval=cfg.checkpoint.interval, total_frames=total, frames=frames)

    # ---- Phase 2: SAC on each seed's NDI reward, K seeds per step ----------------------------------
    # the warm-up: uniform actions per seed, or a BC-pretrained actor's own
    random_warmup = cfg.bc_pretrain.epochs == 0
    agent.policy.uniform = random_warmup and frames < cfg.sac.init_random_frames
    episodes = TrainingEpisodes()  # each seed's collected episodes: lengths and env returns (train/episode_*)
    for data in collector:  # [K, n]: seed k's transitions in row k
        replay_buffer.extend(interleave_seeds(data, k))
        frames += data.shape[1]
        bar.update(data.shape[1])
        metrics, seed_metrics = {}, episodes.update_rows(data)  # each seed's training episodes that ended
        for _ in range(schedule.updates(frames=frames, new_frames=data.shape[1])):
            batch = sampler.sample()  # [K, B]; each seed's NDI reward is computed here
            metrics = agent.updater.step(batch)  # every entry of shape [K]
        if metrics:  # the last update's batch, not one mean per update
            metrics["ndi_reward"] = batch["next", "reward"].reshape(k, -1).mean(1)
        agent.policy.uniform = random_warmup and frames < cfg.sac.init_random_frames
        for seed_metric, c in zip(seed_metrics, critics):  # NWJ bound of each seed's recent transitions
            if cfg.reward.critic == "adaptive" and c.bound is not None:
                seed_metric["train/mi_estimate"] = c.bound
        recorder.record(frames, data.shape[1], metrics, seed_metrics)  # each seed evaluated and logged when due
    bar.close()
    if collector:
        collector.shutdown()
    finals = recorder.finish(env_id=cfg.env.name, frames=frames, episodes=cfg.eval.episodes, max_steps=max_steps)
    run.release()
    return [final["eval_return"] for final in finals]


if __name__ == "__main__":
    main()
