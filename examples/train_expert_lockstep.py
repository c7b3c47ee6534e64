"""Train K seeds of the SAC expert (``train_expert.py``) in lock-step, in one process.

    python examples/train_expert_lockstep.py env=hopper lockstep.seeds=[0,1,2] threads=2

The K seeds' networks are stacked along a leading seed dimension and updated by one batched
pass; each seed has its own env copy, actor noise, replay rows and temperature. Each seed's
folder (``seed<N>`` beside the group's ``lockstep_seeds...``) holds its logs, ``best_policy.pt``
and ``final_policy.pt`` as its own ``train_expert.py`` run would; the group's folder holds the
one checkpoint, so re-running the same command resumes all K.
"""
from __future__ import annotations

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from torchrl_ndi.data import interleave_seeds, make_lockstep_replay_buffer
from torchrl_ndi.envs import make_env
from torchrl_ndi.metrics import TrainingEpisodes
from torchrl_ndi.training import (
    Checkpointer,
    LockstepRecorder,
    LockstepSACAgent,
    make_lockstep_collector,
    progress_bar,
    resume_lockstep_frames,
    seed_evaluators,
    register_lockstep_resolver,
    start_lockstep_run,
    UpdateSchedule,
)

register_lockstep_resolver()


@hydra.main(config_path="config", config_name="train_expert_lockstep", version_base="1.3")
def main(cfg: DictConfig) -> list[float]:
    # checked settings; the group's folder and one per seed, each claimed; threads
    run = start_lockstep_run(OmegaConf.to_container(cfg, resolve=True), run_dir=HydraConfig.get().runtime.output_dir,
                             job_name="train_expert", overrides=HydraConfig.get().overrides.task)  # seeds read as train_expert.py runs
    seeds, device, max_steps, k = run.seeds, run.device, run.max_steps, len(run.seeds)
    if cfg.checkpoint.start_from:
        raise SystemExit("error: checkpoint.start_from is for single runs (train_expert.py); lock-step runs "
                         "resume from their group's own checkpoint.")

    # ---- K stacked SAC agents and their replay buffer (each seed sampled on its own) -------------
    agent = LockstepSACAgent.from_config(make_env(cfg.env.name, device=device), cfg.sac, seeds=seeds, device=device)
    replay_buffer = make_lockstep_replay_buffer(num_seeds=k, capacity=cfg.sac.buffer_size,
                                                batch_size=cfg.sac.batch_size,
                                                generators=agent.sampling_generators, device=device)

    # ---- Per seed: evaluation on its own env (the best true return is kept in its folder) ----------
    evaluators = seed_evaluators(cfg.env.name, agent, run, episodes=cfg.eval.episodes, select_by="return",
                                 keep_policies=cfg.eval.keep_policies, device=device)

    # ---- One checkpoint for the group, and resuming ------------------------------------------
    checkpointer = Checkpointer(run.dir / "checkpoint.pt")
    stateful = {**agent.checkpoint_objects(replay_buffer, run.dir / "replay_buffer"),
                **{f"evaluator_seed{seed}": evaluator for seed, evaluator in zip(seeds, evaluators)}}
    frames = resume_lockstep_frames(checkpointer, stateful, resume=cfg.checkpoint.resume)  # per seed

    total = cfg.sac.total_frames
    collector = make_lockstep_collector(cfg.env.name, agent.policy, seeds=seeds, frames_done=frames, total_frames=total,
                                        frames_per_batch=cfg.sac.frames_per_batch, device=device)
    schedule = UpdateSchedule(utd_ratio=cfg.sac.utd_ratio, init_random_frames=cfg.sac.init_random_frames)
    bar = progress_bar(total=total, initial=frames, desc=f"SAC {cfg.env.name} x{k}", disable=not cfg.progress)
    recorder = LockstepRecorder(agent=agent, run=run, evaluators=evaluators, logger_backend=cfg.logger.backend,
                                checkpointer=checkpointer, stateful=stateful, eval_interval=cfg.eval.interval,
                                checkpoint_interval=cfg.checkpoint.interval, total_frames=total, frames=frames)

    # ---- SAC on the env reward, K seeds per step ----------------------------------------------
    agent.policy.uniform = frames < cfg.sac.init_random_frames  # SAC's warm-up: uniform actions per seed
    episodes = TrainingEpisodes()  # each seed's collected episodes: lengths and env returns (train/episode_*)
    for data in collector:  # [K, n]: seed k's transitions in row k
        replay_buffer.extend(interleave_seeds(data, k))
        frames += data.shape[1]
        bar.update(data.shape[1])
        metrics, seed_metrics = {}, episodes.update_rows(data)  # each seed's training episodes that ended
        for _ in range(schedule.updates(frames=frames, new_frames=data.shape[1])):
            metrics = agent.updater.step(replay_buffer.sample().reshape(k, -1))  # every entry of shape [K]
        agent.policy.uniform = frames < cfg.sac.init_random_frames
        recorder.record(frames, data.shape[1], metrics, seed_metrics)  # each seed evaluated and logged when due; a checkpoint
    bar.close()
    if collector:
        collector.shutdown()
    recorder.finish(env_id=cfg.env.name, frames=frames, episodes=cfg.eval.episodes, max_steps=max_steps)
    run.release()
    return [evaluator.best for evaluator in evaluators]


if __name__ == "__main__":
    main()
