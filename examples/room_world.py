"""Room World, top to bottom: discrete SAC on the SAELBO's MI reward alone, counting the rooms it visits.

    python examples/room_world.py reward.lambda_f=0      # policy entropy only
    python examples/room_world.py reward.lambda_f=0.01   # the SAELBO
    python examples/room_world.py env.name=torchrl_ndi/RoomWorld-v1   # the chain layout

There is no env reward. SAC's entropy bonus is the SAELBO's ``r_pi`` (its temperature learned,
as in NDI); ``MIReward`` adds ``lambda_f * r_f`` with the same fixed Gaussian-kernel critic
NDI uses, scored on every replay batch. After training, the stochastic policy runs
``eval.episodes`` episodes of 100 steps and the script writes how many rooms each one
entered (the start room counted, as Table 4 does; and the ten side rooms alone) to
``results.json``, with the cells it visited.
"""
from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from torchrl.data.replay_buffers.samplers import SliceSampler
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_ndi.agents import Standardizer, make_discrete_sac_actor, make_discrete_sac_loss, make_discrete_sac_qvalue
from torchrl_ndi.atomic_io import atomic_torch_save, atomic_write_text
from torchrl_ndi.envs import ROOM_WORLD_ENV_LAYOUTS, RoomWorldEnv, make_env, rooms_visited
from torchrl_ndi.training import check_config, make_collector, make_run_logger, RunFolder, SACUpdater, UpdateSchedule, progress_bar
from torchrl_ndi.transforms import GaussianKernelCritic, MIReward

log = logging.getLogger("room_world")
EPISODE_STEPS = 100


@hydra.main(config_path="config", config_name="room_world", version_base="1.3")
def main(cfg: DictConfig) -> float:
    check_config(OmegaConf.to_container(cfg, resolve=True), exit_on_error=True)  # bad settings: one line
    run_dir = Path(HydraConfig.get().runtime.output_dir)
    run_folder = RunFolder.claim(run_dir, OmegaConf.to_container(cfg, resolve=True))  # one writer, one config
    device = torch.device(cfg.device)
    torch.manual_seed(cfg.seed)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)

    if cfg.env.name not in ROOM_WORLD_ENV_LAYOUTS:
        raise ValueError(f"room_world.py runs Room World only ({list(ROOM_WORLD_ENV_LAYOUTS)}), got "
                         f"env.name={cfg.env.name!r}.")
    layout = ROOM_WORLD_ENV_LAYOUTS[cfg.env.name]

    # ---- The MI reward: a fixed Gaussian-kernel critic on the grid's cells ---------------------
    # density_ratio: the optimal NWJ critic of a uniform occupancy of the grid, so r_f charges how
    # crowded the policy's recent occupancy is relative to uniform; unit: NDI's MuJoCo critic
    # (offset 1, states in the marginals' own units), whose r_f is bounded by 2 gamma
    cells = torch.as_tensor(RoomWorldEnv(layout).free_cells, device=device)
    if cfg.reward.critic == "density_ratio":
        critic = GaussianKernelCritic.density_ratio_on_grid(cells, bandwidth=cfg.reward.bandwidth).to(device)
        standardization = "critic"
    elif cfg.reward.critic == "unit":
        critic, standardization = GaussianKernelCritic(2, bandwidth=cfg.reward.bandwidth).to(device), "marginals"
    else:
        raise ValueError(f"reward.critic must be density_ratio or unit, got {cfg.reward.critic!r}.")
    # marginals: recent (the last 1000 transitions written), batch (the rest of a uniform batch) or episodes
    # (batches of whole episodes, each transition's marginals the rest of its batch: mostly its own episode)
    if cfg.reward.mi_marginals not in ("recent", "batch", "episodes"):
        raise ValueError(f"reward.mi_marginals must be recent, batch or episodes, got {cfg.reward.mi_marginals!r}.")
    episodes = cfg.reward.mi_marginals == "episodes"
    mi_reward = MIReward(critic, lambda_f=cfg.reward.lambda_f, gamma=cfg.sac.gamma, standardization=standardization,
                         marginals="batch" if episodes else cfg.reward.mi_marginals)

    # ---- Env, discrete SAC agent, replay buffer scored at sample time -------------------------
    train_env = make_env(cfg.env.name, device=device, seed=cfg.seed)
    eval_env = make_env(cfg.env.name, device=device, seed=cfg.seed + 10_000)
    obs_spec, action_spec = train_env.observation_spec["observation"], train_env.action_spec
    hidden = tuple(cfg.sac.hidden_sizes)
    actor = make_discrete_sac_actor(obs_spec, action_spec, hidden_sizes=hidden, device=device,
                                    observation_standardizer=Standardizer.from_data(cells))
    qvalue = make_discrete_sac_qvalue(obs_spec, action_spec, hidden_sizes=hidden, device=device,
                                      observation_standardizer=Standardizer.from_data(cells))
    loss, target_updater = make_discrete_sac_loss(actor, qvalue, action_spec, gamma=cfg.sac.gamma, tau=cfg.sac.tau,
                                                  fixed_alpha=cfg.sac.fixed_alpha)
    sac = SACUpdater(loss, target_updater, actor_lr=cfg.sac.actor_lr, critic_lr=cfg.sac.critic_lr,
                     alpha_lr=cfg.sac.alpha_lr)
    sampler = SliceSampler(slice_len=EPISODE_STEPS, end_key=("next", "done")) if episodes else None
    batch_size = cfg.reward.batch_episodes * EPISODE_STEPS if episodes else cfg.sac.batch_size
    replay_buffer = TensorDictReplayBuffer(storage=LazyTensorStorage(cfg.sac.buffer_size, device=device),
                                           sampler=sampler, batch_size=batch_size, transform=mi_reward)
    logger = make_run_logger(cfg.logger.backend, run_dir, OmegaConf.to_container(cfg, resolve=True))

    total = cfg.sac.total_frames
    collector = make_collector(train_env, actor, frames_done=0, total_frames=total,
                               frames_per_batch=cfg.sac.frames_per_batch,
                               init_random_frames=cfg.sac.init_random_frames, device=device)
    schedule = UpdateSchedule(utd_ratio=cfg.sac.utd_ratio, init_random_frames=cfg.sac.init_random_frames)
    bar = progress_bar(total=total, desc=f"Room World lambda_f={cfg.reward.lambda_f}", disable=not cfg.progress)
    frames, start = 0, time.perf_counter()

    # ---- SAC on r_pi (entropy bonus) + lambda_f r_f --------------------------------------------
    for data in collector:
        data = data.reshape(-1)
        replay_buffer.extend(data)
        frames += data.numel()
        bar.update(data.numel())
        metrics = {}
        for _ in range(schedule.updates(frames=frames, new_frames=data.numel())):
            batch = replay_buffer.sample()
            metrics = {f"train/{k}": v for k, v in sac.step(batch).items()}
            metrics["train/mi_reward"] = batch["next", "reward"].mean()
        metrics["train/rooms_visited_collected"] = rooms_visited(data["next", "observation"].cpu(), layout=layout)
        if logger is not None:
            metrics["train/fps"] = frames / (time.perf_counter() - start)
            for name, value in metrics.items():
                logger.log_scalar(name, float(value), step=frames)
        collector.update_policy_weights_()
    bar.close()
    if collector:
        collector.shutdown()

    # ---- How many rooms the stochastic policy visits in 100 steps --------------------------------
    with set_exploration_type(ExplorationType.RANDOM), torch.no_grad():
        visited, side, occupancy = [], [], {}
        for _ in range(cfg.eval.episodes):
            episode = eval_env.rollout(EPISODE_STEPS, actor)
            positions = torch.cat([episode["observation"][:1], episode["next", "observation"]]).cpu()
            visited.append(rooms_visited(positions, layout=layout))
            side.append(rooms_visited(positions, count_start_room=False, layout=layout))
            for x, y in positions.round().long().tolist():
                occupancy[f"{x},{y}"] = occupancy.get(f"{x},{y}", 0) + 1
    visited_t = torch.tensor(visited, dtype=torch.float32)
    result = {"lambda_f": float(cfg.reward.lambda_f), "seed": int(cfg.seed), "frames": frames,
              "critic": cfg.reward.critic, "rooms_visited_mean": visited_t.mean().item(), "rooms_visited": visited,
              "side_rooms_visited_mean": sum(side) / len(side), "occupancy": occupancy}
    atomic_write_text(json.dumps(result, indent=2), run_dir / "results.json")
    # the sweep runner's common result file; this task's score is the rooms visited
    atomic_torch_save({"actor": actor.state_dict(), "frames": frames, "eval_return": result["rooms_visited_mean"],
                       "metric": "rooms_visited"}, run_dir / "final_policy.pt")
    log.info("lambda_f %g seed %d: %.2f rooms visited on average over %d episodes", cfg.reward.lambda_f, cfg.seed,
             result["rooms_visited_mean"], cfg.eval.episodes)
    run_folder.release()  # the next writer may take the folder
    return result["rooms_visited_mean"]


if __name__ == "__main__":
    main()
