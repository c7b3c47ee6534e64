"""Export a trained SAC expert: its policy, its demonstrations and a manifest with checksums.

    python examples/export_expert.py run_dir=runs/expert/Hopper-v5/seed0

Reads ``best_policy.pt`` (or ``policy_file``, e.g. ``select_expert.py``'s pick) and the Hydra config of a ``train_expert.py`` run, measures the
deterministic expert and a uniform-random policy over ``evaluation_episodes`` episodes,
records ``num_trajectories`` demonstrations (trajectory ``i`` with env seed
``demo_seed + i``; with ``demo_filter=full_length`` only those that run ``max_steps`` steps are
kept, with ``demo_min_return`` only those that return that much, and the manifest lists their seeds) and writes everything into the expert's folder.
"""
from __future__ import annotations

import logging
from pathlib import Path

import gymnasium
import hydra
import mujoco
import torch
import torchrl
from omegaconf import DictConfig, OmegaConf

from torchrl_ndi.agents import make_sac_actor
from torchrl_ndi.envs import make_env
from torchrl_ndi.experts import ExpertManifest, expert_directory, export_expert, record_filtered_trajectories
from torchrl_ndi.training import evaluate_policy

log = logging.getLogger("export_expert")


@hydra.main(config_path="config", config_name="export_expert", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run_dir = Path(cfg.run_dir)
    train_cfg = OmegaConf.load(run_dir / ".hydra" / "config.yaml")
    overrides = OmegaConf.load(run_dir / ".hydra" / "overrides.yaml")
    best = torch.load(run_dir / cfg.policy_file, weights_only=True)
    env_id = train_cfg.env.name

    # ---- The expert actor, rebuilt and loaded ----------------------------------------------
    env = make_env(env_id)
    obs_spec, action_spec = env.observation_spec["observation"], env.action_spec
    actor = make_sac_actor(obs_spec, action_spec, hidden_sizes=tuple(train_cfg.sac.hidden_sizes))
    actor.load_state_dict(best["actor"])

    # ---- Expert and random returns, the normalised score's two ends ---------------------
    eval_env = make_env(env_id, seed=cfg.demo_seed - 1)
    expert = evaluate_policy(eval_env, actor, num_episodes=cfg.evaluation_episodes, max_steps=cfg.max_steps)
    torch.manual_seed(cfg.demo_seed - 1)  # the random policy's actions: repeatable
    random = evaluate_policy(eval_env, lambda td: td.set("action", action_spec.rand()),
                             num_episodes=cfg.evaluation_episodes, max_steps=cfg.max_steps)
    log.info("expert %.1f +- %.1f, random %.1f +- %.1f", expert.mean_return, expert.std_return,
             random.mean_return, random.std_return)

    # ---- Demonstrations ---------------------------------------------------------------------
    if cfg.demo_filter not in ("all", "full_length"):
        raise ValueError(f"demo_filter must be 'all' or 'full_length', got {cfg.demo_filter!r}.")
    full_length, min_return = cfg.demo_filter == "full_length", cfg.demo_min_return
    demos, kept = record_filtered_trajectories(
        env, actor, count=cfg.num_trajectories, demo_seed=cfg.demo_seed, max_steps=cfg.max_steps,
        exploration=cfg.demo_exploration, max_attempts=max(cfg.max_demo_attempts, cfg.num_trajectories),
        full_length=full_length, min_return=min_return)
    demo_filter = ", ".join((["full_length"] if full_length else [])
                            + ([f"return >= {min_return:g}"] if min_return is not None else [])) or "all"
    demo_indices = None if demo_filter == "all" else kept  # unfiltered: trajectory i is seed demo_seed + i
    log.info("kept %d trajectories (%s) of %d recorded: seed offsets %s", len(kept), demo_filter, kept[-1] + 1, kept)
    shipped = cfg.shipped_trajectories if cfg.shipped_trajectories is not None else cfg.num_trajectories
    manifest = ExpertManifest(
        env_id=env_id,
        observation_dim=obs_spec.shape[-1],
        action_dim=action_spec.shape[-1],
        hidden_sizes=list(train_cfg.sac.hidden_sizes),
        gymnasium_version=gymnasium.__version__,
        mujoco_version=mujoco.__version__,
        torchrl_version=torchrl.__version__,
        training_frames=int(best["frames"]),
        training_seed=int(train_cfg.seed),
        command="python examples/train_expert.py " + " ".join(overrides),
        expert_return_mean=expert.mean_return,
        expert_return_std=expert.std_return,
        random_return_mean=random.mean_return,
        random_return_std=random.std_return,
        evaluation_episodes=cfg.evaluation_episodes,
        num_trajectories=cfg.num_trajectories,
        max_steps=cfg.max_steps,
        demo_seed=cfg.demo_seed,
        demo_exploration=cfg.demo_exploration,
        shipped_trajectories=int(shipped),
        demo_indices=demo_indices,
        demo_filter=demo_filter,
    )
    path = export_expert(manifest, actor, demos, expert_directory(env_id, root=cfg.out_root))
    log.info("wrote %s", path)


if __name__ == "__main__":
    main()
