"""The ``torchrl-ndi`` command: train a method, evaluate a saved policy, run or report a sweep.

    torchrl-ndi train ndi env.name=Hopper-v5 seed=1        # examples/ndi_sac.py with these overrides
    torchrl-ndi evaluate runs/ndi_sac/Hopper-v5/made_seed1 --episodes 10
    torchrl-ndi sweep benchmarks/tiers/smoke.yaml --out runs/sweeps/smoke --parallel 2
    torchrl-ndi report runs/sweeps/smoke
    torchrl-ndi export-minari Hopper-v5 --root ~/.minari/datasets   # the shipped demonstrations as a Minari dataset

``train`` runs the method's example script (they stay the readable, top-to-bottom source of each
method): the source checkout's ``examples/`` folder, or the copy that installing a wheel puts in
``<prefix>/share/torchrl-ndi/examples`` (:func:`~torchrl_ndi.sweeps.default_examples_dir`), or
``--examples-dir``. ``sweep`` and ``report`` are ``python -m torchrl_ndi.sweeps``.
"""
from __future__ import annotations

import argparse
import json
import logging
import subprocess
import sys
from pathlib import Path

__all__ = ["main"]


def _train(args: argparse.Namespace) -> int:
    from torchrl_ndi.sweeps.spec import METHOD_SCRIPTS, default_examples_dir

    script = Path(args.examples_dir or default_examples_dir()) / METHOD_SCRIPTS[args.method]
    if not script.is_file():
        sys.stderr.write(f"error: {script} not found: the example scripts are the repository's examples/ "
                         "folder, which pip install puts in <prefix>/share/torchrl-ndi/examples; reinstall "
                         "the package (pip install torchrl-ndi, or pip install -e . in a clone) or pass "
                         "--examples-dir.\n")
        return 2
    return subprocess.call([sys.executable, str(script), *args.overrides])


def _evaluate(args: argparse.Namespace) -> int:
    import torch

    from torchrl_ndi.envs import episode_limit, make_env
    from torchrl_ndi.training import evaluate_policy, load_policy

    torch.manual_seed(args.seed)
    actor, record, env_id = load_policy(args.run_dir, which=args.which, device=args.device)
    env = make_env(env_id, device=args.device, seed=args.seed)
    result = evaluate_policy(env, actor, num_episodes=args.episodes, max_steps=episode_limit(env_id, args.max_steps))
    summary = {"run_dir": str(args.run_dir), "policy": args.which, "env": env_id, "episodes": args.episodes,
               "seed": args.seed, "return_mean": result.mean_return, "return_std": result.std_return,
               "episode_length_mean": result.lengths.float().mean().item(),
               "saved_at_frames": int(record.get("frames", -1))}
    print(json.dumps(summary, indent=1))
    return 0


def _export_minari(args: argparse.Namespace) -> int:
    from torchrl_ndi.experts import available_experts, export_minari

    if args.env_id not in available_experts():
        sys.stderr.write(f"error: no shipped expert for {args.env_id!r}; experts exist for {available_experts()}.\n")
        return 2
    folder = export_minari(args.env_id, root=args.root, dataset_id=args.dataset_id)
    print(json.dumps({"env": args.env_id, "dataset_dir": str(folder)}, indent=1))
    return 0


def _sweeps(argv: list[str]) -> int:
    from torchrl_ndi.sweeps.__main__ import main as sweeps_main

    return sweeps_main(argv)


def main(argv: list[str] | None = None) -> int:
    from torchrl_ndi.sweeps.spec import METHOD_SCRIPTS

    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] in ("sweep", "report"):  # the sweep CLI's own options, unchanged
        return _sweeps(["run" if argv[0] == "sweep" else "report", *argv[1:]])
    parser = argparse.ArgumentParser(prog="torchrl-ndi", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    train = sub.add_parser("train", help="run a method's example script with Hydra overrides")
    train.add_argument("method", choices=sorted(METHOD_SCRIPTS))
    train.add_argument("overrides", nargs="*", help="Hydra overrides, e.g. env.name=Hopper-v5 seed=1")
    train.add_argument("--examples-dir", default=None)
    ev = sub.add_parser("evaluate", help="evaluate a run folder's saved policy on the env's own reward")
    ev.add_argument("run_dir", type=Path)
    ev.add_argument("--which", choices=["best", "final"], default="best")
    ev.add_argument("--episodes", type=int, default=10)
    ev.add_argument("--seed", type=int, default=0, help="env and torch seed of the evaluation")
    ev.add_argument("--max-steps", type=int, default=None, help="episode limit (default: the env's registered one)")
    ev.add_argument("--device", default="cpu")
    mx = sub.add_parser("export-minari", help="write a shipped expert's demonstrations as a Minari dataset")
    mx.add_argument("env_id", help="a task with a shipped expert, e.g. Hopper-v5")
    mx.add_argument("--root", default=None, help="Minari's datasets folder (default: $MINARI_DATASETS_PATH or "
                    "~/.minari/datasets)")
    mx.add_argument("--dataset-id", default=None, help="default: torchrl-ndi/<task>/expert-v0")
    sub.add_parser("sweep", help="run or resume a sweep (python -m torchrl_ndi.sweeps run ...)")
    sub.add_parser("report", help="write a sweep's report (python -m torchrl_ndi.sweeps report ...)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(message)s")
    if args.command == "evaluate" and args.episodes < 1:
        parser.error("--episodes must be >= 1")
    commands = {"train": _train, "evaluate": _evaluate, "export-minari": _export_minari}
    return commands[args.command](args)


if __name__ == "__main__":
    sys.exit(main())
