"""K seeds of GAIL with SAC (``gail_sac.py``) trained in lock-step, in one process.

Ho & Ermon, "Generative Adversarial Imitation Learning", NeurIPS 2016 (a baseline of Kim et al., NeurIPS 2021).

    python examples/gail_sac_lockstep.py lockstep.seeds=[0,1,2]                   # PointReach
    python examples/gail_sac_lockstep.py env=hopper lockstep.seeds=[0,1,2,3,4] threads=2

Each seed is a GAIL run of its own -- demonstrations, discriminator and its optimiser, reward,
env copy, actor noise, replay and expert sampling, temperature and evaluation -- written to the
folder its ``gail_sac.py`` run would use (``seed<N>``). Their SAC networks are stacked and
updated in one batched pass; each seed's discriminator then takes its own step on its own
policy batch against its own expert batch. The group's folder holds the one checkpoint.
"""
from __future__ import annotations

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from torchrl_ndi.data import interleave_seeds, make_lockstep_replay_buffer
from torchrl_ndi.envs import make_env
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.metrics import TrainingEpisodes
from torchrl_ndi.training import (
    Checkpointer,
    GAILDiscriminator,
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
from torchrl_ndi.transforms import PerSeedTransform

register_lockstep_resolver()


@hydra.main(config_path="config", config_name="gail_sac_lockstep", version_base="1.3")
def main(cfg: DictConfig) -> list[float]:
    # checked settings; the group's folder and one per seed, each claimed; threads
    run = start_lockstep_run(OmegaConf.to_container(cfg, resolve=True), run_dir=HydraConfig.get().runtime.output_dir,
                             job_name="gail_sac", overrides=HydraConfig.get().overrides.task)  # seeds read as gail_sac.py runs
    seeds, device, max_steps, k = run.seeds, run.device, run.max_steps, len(run.seeds)
    if cfg.discriminator.stop_on_saturation:
        raise SystemExit("error: discriminator.stop_on_saturation is not supported in lock-step yet (the seeds would "
                         "stop at different steps); run its seeds with gail_sac.py.")

    # ---- Per seed: demonstrations, and a discriminator with its optimiser and reward -----------
    demos, discriminators = [], []
    for seed in seeds:
        torch.manual_seed(seed)  # as a single run seeds torch first
        seed_demos = expert_demonstrations(cfg.env.name, seed=seed, **cfg.demonstrations).to(device)
        demos.append(seed_demos.select("observation", "action"))
        discriminators.append(GAILDiscriminator.from_config(cfg.discriminator, seed_demos, gamma=cfg.sac.gamma,
                                                            device=device))

    # ---- K stacked SAC agents, optionally BC-pretrained seed by seed (Table 8) --------------------
    agent = LockstepSACAgent.from_config(make_env(cfg.env.name, device=device), cfg.sac, seeds=seeds, device=device)
    checkpointer = Checkpointer(run.dir / "checkpoint.pt")
    if cfg.bc_pretrain.epochs > 0 and not (cfg.checkpoint.resume and checkpointer.exists()):
        agent.pretrain_bc(demos, epochs=cfg.bc_pretrain.epochs, lr=cfg.bc_pretrain.lr, progress=cfg.progress)

    # ---- One replay buffer, each seed's rows scored by its own current discriminator at sample time --
    replay_buffer = make_lockstep_replay_buffer(num_seeds=k, capacity=cfg.sac.buffer_size,
                                                batch_size=cfg.sac.batch_size, generators=agent.sampling_generators,
                                                device=device, transform=PerSeedTransform([d.transform for d in
                                                                                            discriminators]))

    # ---- Per seed: evaluation (the best true return, as gail_sac.py); one checkpoint for the group -----
    evaluators = seed_evaluators(cfg.env.name, agent, run, episodes=cfg.eval.episodes, select_by="return",
                                 device=device)
    stateful = {**agent.checkpoint_objects(replay_buffer, run.dir / "replay_buffer"),
                **{f"discriminator_seed{seed}": d.network for seed, d in zip(seeds, discriminators)},
                **{f"disc_opt_seed{seed}": d.optimizer for seed, d in zip(seeds, discriminators)},
                **{f"evaluator_seed{seed}": evaluator for seed, evaluator in zip(seeds, evaluators)}}
    frames = resume_lockstep_frames(checkpointer, stateful, resume=cfg.checkpoint.resume)  # per seed

    total = cfg.sac.total_frames
    collector = make_lockstep_collector(cfg.env.name, agent.policy, seeds=seeds, frames_done=frames, total_frames=total,
                                        frames_per_batch=cfg.sac.frames_per_batch, device=device)
    schedule = UpdateSchedule(utd_ratio=cfg.sac.utd_ratio, init_random_frames=cfg.sac.init_random_frames)
    bar = progress_bar(total=total, initial=frames, desc=f"GAIL-SAC x{k}", disable=not cfg.progress)
    recorder = LockstepRecorder(agent=agent, run=run, evaluators=evaluators, logger_backend=cfg.logger.backend,
                                checkpointer=checkpointer, stateful=stateful, eval_interval=cfg.eval.interval,
                                checkpoint_interval=cfg.checkpoint.interval, total_frames=total, frames=frames)
    updates = 0

    # ---- SAC on each seed's discriminator reward, and each seed's discriminator step ---------------
    random_warmup = cfg.bc_pretrain.epochs == 0  # a BC-pretrained actor collects the warm-up itself
    agent.policy.uniform = random_warmup and frames < cfg.sac.init_random_frames
    episodes = TrainingEpisodes()  # each seed's collected episodes: lengths and env returns (train/episode_*)
    for data in collector:  # [K, n]: seed k's transitions in row k
        replay_buffer.extend(interleave_seeds(data, k))
        frames += data.shape[1]
        bar.update(data.shape[1])
        metrics, seed_metrics = {}, episodes.update_rows(data)  # each seed's training episodes that ended
        for _ in range(schedule.updates(frames=frames, new_frames=data.shape[1])):
            batch = replay_buffer.sample().reshape(k, -1)  # scored by each seed's current discriminator
            metrics = agent.updater.step(batch)  # every entry of shape [K]
            updates += 1
            if updates % cfg.discriminator.update_every == 0:  # each seed's policy batch against its expert one
                for index, (gail, seed_demos, gen) in enumerate(zip(discriminators, demos,
                                                                     agent.sampling_generators)):
                    expert = seed_demos[torch.randint(0, seed_demos.shape[0], (cfg.sac.batch_size,), generator=gen)]
                    seed_metrics[index].update({f"train/{name}": v for name, v in gail.step(batch[index], expert).items()})
        if metrics:  # the last update's batch, not one mean per update
            metrics["gail_reward"] = batch["next", "reward"].reshape(k, -1).mean(1)
        agent.policy.uniform = random_warmup and frames < cfg.sac.init_random_frames
        recorder.record(frames, data.shape[1], metrics, seed_metrics)  # each seed evaluated and logged when due
    bar.close()
    if collector:
        collector.shutdown()
    finals = recorder.finish(env_id=cfg.env.name, frames=frames, episodes=cfg.eval.episodes, max_steps=max_steps)
    run.release()
    return [final["eval_return"] for final in finals]


if __name__ == "__main__":
    main()
