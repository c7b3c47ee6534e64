"""BC's early stopping on one demonstration: does an epoch-counted patience stop too soon?

``fit_bc`` stops when the held-out pairs' loss has not improved for ``patience`` epochs. An
epoch is ``ceil(n_train / batch_size)`` gradient steps, so on a short demonstration (PointReach:
45 training pairs, one step an epoch) ``patience=20`` is 20 Adam steps, and the 5 held-out pairs'
loss can stay flat that long while the fit improves (session 32: an untrained policy kept). This
script fits BC as ``examples/bc.py`` does (2 x 256 tanh-Gaussian, standardised observations, NLL,
lr 1e-3, batch 256, 10 % held out, at most 1000 epochs) from one demonstration under a few stopping
rules, and reports per task and seed the gradient steps taken, the epoch kept and the
deterministic policy's return over evaluation episodes, normalised by the task's reference
returns ``(R - R_random) / (R_expert - R_random)``:

- ``patience-20``: ``patience=20``, the example's default before this script;
- ``patience-20+min-N``: the same, but no stop before ``N`` gradient steps (``min_updates``);
- ``all-epochs``: no early stopping, the best held-out epoch of all 1000 kept.

Usage::

    python benchmarks/bc_early_stopping.py --out benchmarks/results/bc_early_stopping.md
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import torch

from torchrl_ndi.agents import Standardizer, make_sac_actor
from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.envs import POINT_REACH_ID, episode_limit, make_env
from torchrl_ndi.experts import expert_demonstrations, reference_returns
from torchrl_ndi.metrics import normalized_score
from torchrl_ndi.training import evaluate_policy, fit_bc

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import report_header  # noqa: E402

RULES = {
    "patience-20": {"patience": 20, "min_updates": 0},
    "patience-20+min-400": {"patience": 20, "min_updates": 400},
    "patience-20+min-800": {"patience": 20, "min_updates": 800},
    "all-epochs": {"patience": None, "min_updates": 0},
}


def fit_and_score(env_id: str, seed: int, rule: dict, *, episodes: int, epochs: int) -> dict:
    """One BC fit from one demonstration under ``rule``; its steps, kept epoch and normalised return."""
    torch.manual_seed(seed)
    demos = expert_demonstrations(env_id, num_trajectories=1, seed=seed)
    env = make_env(env_id, seed=seed + 10_000)
    actor = make_sac_actor(env.observation_spec["observation"], env.action_spec, hidden_sizes=(256, 256),
                           observation_standardizer=Standardizer.from_data(demos["observation"]))
    start = time.perf_counter()
    fit = fit_bc(actor, demos, epochs=epochs, seed=seed, progress=False, **rule)
    seconds = time.perf_counter() - start
    steps = fit.updates
    result = evaluate_policy(env, actor, num_episodes=episodes, max_steps=episode_limit(env_id, None))
    ref = reference_returns(env_id)
    score = normalized_score(torch.tensor([result.mean_return]), random_return=ref.random_mean,
                             expert_return=ref.expert_mean).item()
    return {"epochs": len(fit.train_loss), "steps": steps, "best_epoch": fit.best_epoch, "return": result.mean_return,
            "score": score, "seconds": seconds}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--envs", nargs="+", default=[POINT_REACH_ID, "Hopper-v5", "Walker2d-v5", "HalfCheetah-v5"])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    p.add_argument("--rules", nargs="+", default=list(RULES), choices=list(RULES))
    p.add_argument("--episodes", type=int, default=5)
    p.add_argument("--epochs", type=int, default=1000, help="the upper bound, examples/bc.py's bc.epochs")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    command, _, lines = report_header("BC's early stopping on one demonstration", "bc_early_stopping.py",
                                      args.threads)
    lines += ["", "Each cell: normalised score of the deterministic policy (mean return over "
              f"{args.episodes} episodes), then gradient steps taken and the epoch kept. The last column: the "
              "rule's mean score over the seeds.", "",
              "| task | rule | " + " | ".join(f"seed {s}" for s in args.seeds) + " | mean score |",
              "|---|---|" + "---|" * len(args.seeds) + "---|"]
    for env_id in args.envs:
        for name in args.rules:
            cells, scores = [], []
            for seed in args.seeds:
                r = fit_and_score(env_id, seed, RULES[name], episodes=args.episodes, epochs=args.epochs)
                scores.append(r["score"])
                cells.append(f"{r['score']:.2f} ({r['steps']} steps, epoch {r['best_epoch']})")
                print(env_id, name, seed, r, flush=True)
            lines.append(f"| {env_id} | {name} | " + " | ".join(cells) + f" | {statistics.mean(scores):.2f} |")
        atomic_write_text("\n".join(lines) + "\n", args.out)  # after each task: a partial report survives
    print(command)


if __name__ == "__main__":
    main()
