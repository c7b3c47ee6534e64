"""Pick an expert among the policies a training run kept, by their return on held-out episodes.

    python examples/select_expert.py run_dir=runs/expert/Ant-v5/seed0

``train_expert.py eval.keep_policies=true`` writes every evaluated policy to
``policies/policy_<frames>.pt``. ``best_policy.pt`` is the one whose training evaluation ran
highest, and on a task with noisy returns (Ant-v5, whose episodes end when the torso leaves
its healthy height) that pick is partly luck. This script scores every kept policy on the same
``episodes`` held-out episodes, writes the table to ``selection.csv`` and the winner to
``selected_policy.pt``; ``export_expert.py policy_file=selected_policy.pt`` then measures it on
a third set of episodes, so the shipped number is not the one it was chosen by. With
``finalists=k`` the best ``k`` of that round are scored again on ``finalist_episodes`` fresh
episodes and the winner is the best of the second round.
"""
from __future__ import annotations

import logging
from pathlib import Path

import hydra
import torch
from omegaconf import DictConfig

from torchrl_ndi.agents import make_sac_actor
from torchrl_ndi.atomic_io import atomic_torch_save, atomic_write_text
from torchrl_ndi.envs import make_env
from torchrl_ndi.training import load_run_config, score_policies

log = logging.getLogger("select_expert")


@hydra.main(config_path="config", config_name="select_expert", version_base="1.3")
def main(cfg: DictConfig) -> None:
    run_dir = Path(cfg.run_dir)
    train_cfg = load_run_config(run_dir)  # the training run's config; a folder without one is named in the error
    if cfg.threads:
        torch.set_num_threads(cfg.threads)

    # ---- Score every kept policy from min_frames on, all on the same held-out episodes --------
    env = make_env(train_cfg["env"]["name"])
    actor = make_sac_actor(env.observation_spec["observation"], env.action_spec,
                           hidden_sizes=tuple(train_cfg["sac"]["hidden_sizes"]))
    scores = score_policies(env, actor, sorted(run_dir.glob(cfg.candidates)), seed=cfg.seed, episodes=cfg.episodes,
                            max_steps=cfg.max_steps, min_frames=cfg.min_frames)
    for s in scores:
        log.info("%d frames: training %.1f, held-out %.1f +- %.1f (%d of %d full episodes)", s.frames,
                 s.training_return, s.result.mean_return, s.result.std_return, s.full_episodes, cfg.episodes)
    ranked = sorted(scores, key=lambda s: s.result.mean_return, reverse=True)

    # ---- Optionally, a second round for the finalists on fresh episodes -----------------------
    final = {}
    if cfg.finalists > 0:
        finalists = score_policies(env, actor, [s.path for s in ranked[:cfg.finalists]], seed=cfg.finalist_seed,
                                   episodes=cfg.finalist_episodes, max_steps=cfg.max_steps)
        final = {s.path: s for s in finalists}
        for s in finalists:
            log.info("finalist %d frames: %.1f +- %.1f over %d episodes (%d full)", s.frames, s.result.mean_return,
                     s.result.std_return, cfg.finalist_episodes, s.full_episodes)
    rows = ["frames,training_return,heldout_return_mean,heldout_return_std,heldout_full_episodes,"
            "final_return_mean,final_return_std,final_full_episodes,file"]
    for s in scores:
        f = final.get(s.path)
        second = f"{f.result.mean_return:.1f},{f.result.std_return:.1f},{f.full_episodes}" if f else ",,"
        rows.append(f"{s.frames},{s.training_return:.1f},{s.result.mean_return:.1f},{s.result.std_return:.1f},"
                    f"{s.full_episodes},{second},{s.path.name}")
    atomic_write_text("\n".join(rows) + "\n", run_dir / "selection.csv")

    # ---- The winner, in best_policy.pt's format ----------------------------------------------
    if final:
        best = max(final.values(), key=lambda s: s.result.mean_return)
        seed, episodes = cfg.finalist_seed, cfg.finalist_episodes
    else:
        best, seed, episodes = ranked[0], cfg.seed, cfg.episodes
    record = torch.load(best.path, weights_only=True)
    record.update(score=best.result.mean_return, select_by="heldout_return", heldout_episodes=int(episodes),
                  heldout_seed=int(seed))
    atomic_torch_save(record, run_dir / cfg.out)
    log.info("selected %s (%d frames): held-out %.1f +- %.1f", best.path.name, best.frames,
             best.result.mean_return, best.result.std_return)


if __name__ == "__main__":
    main()
