"""Our SAC against Stable-Baselines3's SAC on a task's own reward, same settings, paired seeds.

    # one run (resumable: re-run the same command after an interruption)
    python benchmarks/learner_vs_sb3.py run --impl ours --env Hopper-v5 --seed 0 --frames 300000 --out /root/learner
    python benchmarks/learner_vs_sb3.py run --impl sb3  --env Hopper-v5 --seed 0 --frames 300000 --out /root/learner
    # the fast path's equivalence check at this horizon: ours on TorchRL's own SACLoss (``ours-reference``)
    python benchmarks/learner_vs_sb3.py run --impl ours --tag reference --env Hopper-v5 --seed 0 --frames 300000 \
        --out /root/learner --override sac.implementation=torchrl sac.optimizer_layout=separate sac.lean_policy=false
    # light copies of our runs (no replay buffer) to commit, and back as run folders next session
    python benchmarks/learner_vs_sb3.py pack /root/learner
    python benchmarks/learner_vs_sb3.py unpack /root/learner
    # copy the curves of every finished or partial run under --out into --results/curves/, then
    # write the table, curves and Welch tests of all the curves there (earlier sessions' included)
    python benchmarks/learner_vs_sb3.py report /root/learner --results benchmarks/results/learner_vs_sb3

Settings shared by both (issue 15's protocol): 1 torch thread, 1000 uniformly random frames
first, batch 256, one gradient update per env step, 256 x 256 ReLU networks for actor and twin
critics, Adam 3e-4, gamma 0.99, tau 0.005, learned temperature towards -dim(A) from 1.0, replay
of 1M, and a deterministic evaluation over 5 episodes every 10k env steps on an evaluation env
seeded ``seed + 10000``.

``--impl ours`` runs ``examples/train_expert.py`` (the library's default SAC; ``--override``
adds Hydra overrides, e.g. ``sac.implementation=torchrl``); ``--impl sb3`` runs
``stable_baselines3.SAC`` (``pip install -e ".[bench]"``), checkpointing model and replay buffer
every 25k steps so it resumes too. Both write ``logs/scalars/eval/return.csv`` (``step,value``)
in their run folder, which the report reads.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from committed_curves import SCALARS, copy_run_curves, read_curve  # noqa: E402
from sac_throughput import report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402
from torchrl_ndi.sweeps.report import read_scalar_csv  # noqa: E402
from torchrl_ndi.training import checkpoint_frames, pack_run, unpack_runs  # noqa: E402
EVAL_INTERVAL, EVAL_EPISODES, RANDOM_FRAMES, CHECKPOINT_INTERVAL = 10_000, 5, 1000, 25_000
#: The scalars a report copies from each run folder (the first, the return curve, lists the run).
COPIED = ("eval/return.csv", "train/alpha.csv", "eval/imitation_return.csv")
CURVE = SCALARS / COPIED[0]
#: Where ``pack`` writes light copies of our runs (``<env>/<impl>/seed<N>``), committed so runs resume.
PACKS = ROOT / "benchmarks" / "checkpoints" / "learner_vs_sb3"


def run_dir(out: Path, impl: str, env: str, seed: int, tag: str) -> Path:
    return out / env / (impl if not tag else f"{impl}-{tag}") / f"seed{seed}"


def run_ours(args: argparse.Namespace, folder: Path) -> None:
    """The library's default SAC through ``examples/train_expert.py`` (which resumes by itself)."""
    cmd = [sys.executable, str(ROOT / "examples" / "train_expert.py"), f"env.name={args.env}", f"seed={args.seed}",
           "threads=1", "progress=false", f"sac.total_frames={args.frames}",
           f"sac.init_random_frames={RANDOM_FRAMES}", "sac.frames_per_batch=50", "sac.batch_size=256",
           "sac.utd_ratio=1.0", f"eval.interval={EVAL_INTERVAL}", f"eval.episodes={EVAL_EPISODES}",
           f"checkpoint.interval={CHECKPOINT_INTERVAL}", f"hydra.run.dir={folder}", *args.override]
    atomic_write_text(" ".join(cmd) + "\n", folder / "command.txt")
    subprocess.run(cmd, check=True, env={**os.environ, "OMP_NUM_THREADS": "1"})


def _sb3_evaluate(model, env, episodes: int) -> float:
    returns = []
    for _ in range(episodes):
        obs, _ = env.reset()
        done, total = False, 0.0
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    return statistics.fmean(returns)


def run_sb3(args: argparse.Namespace, folder: Path) -> None:
    """Stable-Baselines3's SAC with the shared settings, evaluated and checkpointed in chunks."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import SAC

    torch.set_num_threads(1)
    atomic_write_text(" ".join([sys.executable, *sys.argv]) + "\n", folder / "command.txt")
    curve = folder / CURVE
    state_path, model_path, buffer_path = folder / "state.json", folder / "model.zip", folder / "buffer.pkl"
    eval_env = gym.make(args.env)
    if state_path.exists():
        state = json.loads(state_path.read_text())
        model = SAC.load(model_path, env=gym.make(args.env), device="cpu")
        model.load_replay_buffer(buffer_path)
        # the curve keeps only the evaluations the checkpoint covers (a kill after it repeats them)
        kept = [(x, v) for x, v in zip(*read_scalar_csv(curve)) if x <= state["frames"]]
        atomic_write_text("".join(f"{x},{v}\n" for x, v in kept), curve)
        eval_env.reset(seed=args.seed + 10_000 + state["frames"])
    else:
        state = {"frames": 0}
        model = SAC("MlpPolicy", gym.make(args.env), learning_rate=3e-4, buffer_size=1_000_000,
                    learning_starts=RANDOM_FRAMES, batch_size=256, tau=0.005, gamma=0.99, train_freq=1,
                    gradient_steps=1, ent_coef="auto", policy_kwargs={"net_arch": [256, 256]}, seed=args.seed,
                    device="cpu")
        eval_env.reset(seed=args.seed + 10_000)
        atomic_write_text("", curve)
    start, start_frames = time.perf_counter(), state["frames"]  # a resumed run's rate counts its own frames
    while state["frames"] < args.frames:
        chunk = min(EVAL_INTERVAL, args.frames - state["frames"])
        model.learn(total_timesteps=chunk, reset_num_timesteps=False)
        state["frames"] += chunk
        value = _sb3_evaluate(model, eval_env, EVAL_EPISODES)
        with curve.open("a") as f:
            f.write(f"{state['frames']},{value}\n")
        print(f"frames {state['frames']}: eval return {value:.1f}, "
              f"{(state['frames'] - start_frames) / (time.perf_counter() - start):.1f} fps", flush=True)
        # at the first evaluation past each multiple of the interval (the chunks are evaluation-sized:
        # a test for exact multiples checkpointed only every 50k)
        crossed = state["frames"] // CHECKPOINT_INTERVAL > (state["frames"] - chunk) // CHECKPOINT_INTERVAL
        if crossed or state["frames"] >= args.frames:
            model.save(folder / "model.tmp.zip")
            model.save_replay_buffer(folder / "buffer.tmp.pkl")
            os.replace(folder / "model.tmp.zip", model_path)
            os.replace(folder / "buffer.tmp.pkl", buffer_path)
            atomic_write_text(json.dumps(state), state_path)  # last: it says the two above are complete


def report(args: argparse.Namespace) -> None:
    """Mean [min, max] per implementation at each evaluation, Welch tests, and a curve plot per task."""
    from scipy import stats

    out = Path(args.out_dir) if args.out_dir else None
    results = Path(args.results)
    results.mkdir(parents=True, exist_ok=True)
    _, _, lines = report_header("Our SAC against Stable-Baselines3's SAC (issue 15)", "learner_vs_sb3.py", threads=1)
    lines += ["", "- `sb3`: Stable-Baselines3's SAC on the env's own reward",
              "- `ours`: the library's default SAC (`examples/train_expert.py`) on the env's own reward: the oracle",
              "- `ours-reference`: the same with TorchRL's own `SACLoss`, three Adam optimisers and the actor itself "
              "as the collection policy (`--tag reference --override sac.implementation=torchrl "
              "sac.optimizer_layout=separate sac.lean_policy=false`): the fast path's equivalence check at this "
              "horizon",
              "- the curves are copies under `curves/<env>/<impl>/seed<N>/`; the seed-0 runs of 2026-12-16 (to "
              "210k and 240k steps, and NDI runs beside them) were reported before copies were kept: their table "
              "is in this file's history at commit 3fedef2",
              "- Walker2d-v5 `sb3` seed 0: its first run (2026-12-20) was lost with its machine beyond its 100k "
              "checkpoint; the run resumed from that checkpoint (2026-12-21), and again at 150k and 250k. SB3's "
              "checkpoint holds neither its random state nor the episode under way, so from 100k on this curve is "
              "not the lost run's (to 230k: "
              "in this file's history at commit 37cf630); it is the same run to 100k"]
    lines += ["", "Each run's command is in `commands.txt`; the protocol is the docstring of "
              "`benchmarks/learner_vs_sb3.py`. Runs of one table ran side by side on the same machine, 1 thread "
              "each, beside other jobs; returns do not depend on the load, wall times do.", ""]
    # copy every run's curves into the results folder, then read only the copies: runs of earlier
    # sessions (whose folders are gone) stay in the table beside the ones just copied
    curves_root = results / "curves"
    for seed_dir in sorted(out.glob("*/*/seed*")) if out is not None else []:
        copy_run_curves(seed_dir, curves_root / seed_dir.relative_to(out), COPIED, extra_files=("command.txt",))
    commands = []
    for env_dir in sorted(p for p in curves_root.iterdir() if p.is_dir()) if curves_root.is_dir() else []:
        impls, folders = {}, {}
        for impl_dir in sorted(p for p in env_dir.iterdir() if p.is_dir()):
            seeds = {}
            for seed_dir in sorted(impl_dir.glob("seed*")):
                curve = read_curve(seed_dir, COPIED[0])
                if curve:
                    seeds[seed_dir.name] = curve
                    folders.setdefault(impl_dir.name, {})[seed_dir.name] = seed_dir
                    if (seed_dir / "command.txt").exists():
                        commands.append((seed_dir / "command.txt").read_text().strip())
            if seeds:
                impls[impl_dir.name] = seeds
        if not impls:
            continue
        names = sorted(impls, key=lambda n: (n != "sb3", n))
        steps = sorted({s for seeds in impls.values() for c in seeds.values() for s in c})
        lines += [f"## {env_dir.name}", "", "| env steps | " + " | ".join(
            f"{n} ({len(impls[n])} seeds): mean [min, max]" for n in names) + " |", "|---|" + "---|" * len(names)]
        for step in steps:
            cells = []
            for n in names:
                vals = [c[step] for c in impls[n].values() if step in c]
                cells.append(f"{statistics.fmean(vals):.0f} [{min(vals):.0f}, {max(vals):.0f}] (n={len(vals)})"
                             if vals else "")
            lines.append(f"| {step} | " + " | ".join(cells) + " |")
        # per run: the mean of its curve over the evaluations it shares with the baseline's runs (area under
        # the curve): every implementation against SB3's, and a variant of ours (``ours-<tag>``) against ours
        for base in ("sb3", "ours"):
            others = [n for n in names if n != base and (base == "sb3" or n.startswith("ours-"))]
            if base in impls and others:
                lines += ["", f"Mean of each run's curve over the evaluations that it and every `{base}` run reached, "
                              f"and a two-sided Welch t-test of those means against `{base}`'s (2+ seeds each):", ""]
                lines += [line for n in others if (line := _curve_mean_test(impls, n, base, stats))]
        lines.append("")
        for scalar, what in (("train/alpha.csv", "SAC's learned temperature, the last value logged at or "
                              "before each evaluation"),
                             ("eval/imitation_return.csv", "the imitation reward's return of the evaluation "
                              "episodes (NDI runs)")):
            lines += _scalar_table(folders, scalar, what, steps)
        _plot(impls, env_dir.name, results / f"{env_dir.name}.png")
        lines += [f"![{env_dir.name}]({env_dir.name}.png)", ""]
    atomic_write_text("\n".join(commands) + "\n", results / "commands.txt")
    atomic_write_text("\n".join(lines) + "\n", results / "README.md")
    print("\n".join(lines))


def _curve_mean_test(impls: dict[str, dict[str, dict[int, float]]], name: str, base: str, stats) -> str:
    """One line: each run's curve mean over the evaluations every run of ``name`` and ``base`` reached, and Welch's test."""
    runs = list(impls[name].values()) + list(impls[base].values())
    common = sorted(set.intersection(*(set(c) for c in runs)))
    if not common:
        return ""
    auc = {m: [statistics.fmean(c[x] for x in common) for c in impls[m].values()] for m in (name, base)}
    line = (f"- {name} vs {base}, {len(common)} evaluations up to {common[-1]} steps: "
            + ", ".join(f"{v:.0f}" for v in auc[name]) + " against " + ", ".join(f"{v:.0f}" for v in auc[base]))
    if len(auc[name]) >= 2 and len(auc[base]) >= 2:
        t = stats.ttest_ind(auc[name], auc[base], equal_var=False)
        line += f"; t = {t.statistic:.2f}, p = {t.pvalue:.3f}"
    return line


def _scalar_table(folders: dict[str, dict[str, Path]], name: str, what: str, steps: list[int]) -> list[str]:
    """A table of one logged scalar at the evaluation steps, for the runs that logged it (one column a run)."""
    runs = {f"{impl} {seed}": read_curve(folder, name) for impl, seeds in folders.items()
            for seed, folder in seeds.items()}
    runs = {k: v for k, v in runs.items() if v}
    if not runs:
        return []
    lines = [f"`{name}`: {what}.", "", "| env steps | " + " | ".join(runs) + " |",
             "|---|" + "---|" * len(runs)]
    for step in steps:
        cells = []
        for curve in runs.values():
            before = [x for x in curve if x <= step]
            cells.append(f"{curve[max(before)]:.3g}" if before and step <= max(curve) else "")
        if any(cells):
            lines.append(f"| {step} | " + " | ".join(cells) + " |")
    return lines + [""]


def _plot(impls: dict[str, dict[str, dict[int, float]]], title: str, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for i, (name, seeds) in enumerate(sorted(impls.items())):
        for j, curve in enumerate(seeds.values()):
            xs = sorted(curve)
            ax.plot(xs, [curve[x] for x in xs], color=f"C{i}", alpha=0.8, label=name if j == 0 else None)
    ax.set_xlabel("env steps")
    ax.set_ylabel(f"deterministic return ({EVAL_EPISODES} episodes)")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def pack(args: argparse.Namespace) -> None:
    """Light copies (no replay buffer) of our runs' folders under OUT into ``--into``, to commit, so that a run
    goes on next session when OUT is gone (``unpack``). SB3's runs keep their own checkpoint format and are not
    packed."""
    out, into = Path(args.out_dir), Path(args.into)
    for run in sorted(out.glob("*/ours*/seed*")):
        if checkpoint_frames(run) is None:
            print(f"{run}: no checkpoint, not packed")
            continue
        dest = pack_run(run, into / run.relative_to(out))
        print(f"{run}: checkpoint at {checkpoint_frames(dest)} frames in {dest}")


def unpack(args: argparse.Namespace) -> None:
    """The light copies under ``--into`` back as run folders under OUT, where re-running a run's command resumes
    it; a run folder already at or beyond its copy is left alone."""
    for target, frames, unpacked in unpack_runs(args.into, args.out_dir, pattern="*/ours*/seed*"):
        print(f"{target}: light checkpoint at {frames} frames" if unpacked
              else f"{target}: left as it is (checkpoint at {frames} frames)")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("--impl", choices=("ours", "sb3"), required=True)
    r.add_argument("--env", default="Hopper-v5")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--frames", type=int, default=300_000)
    r.add_argument("--out", required=True, help="folder of all runs (outside the repository)")
    r.add_argument("--tag", default="", help="a name for a variant (with --override)")
    r.add_argument("--override", nargs="*", default=[], help="extra Hydra overrides for --impl ours")
    s = sub.add_parser("report")
    s.add_argument("out_dir", nargs="?", default="", help="folder of the runs (omit to report the committed curves only)")
    s.add_argument("--results", default=str(ROOT / "benchmarks" / "results" / "learner_vs_sb3"))
    for name, what in (("pack", "light copies of our runs' folders, to commit"),
                       ("unpack", "the committed light copies back as run folders")):
        k = sub.add_parser(name, help=what)
        k.add_argument("out_dir", help="folder of all runs (outside the repository)")
        k.add_argument("--into", default=str(PACKS))
    args = p.parse_args()
    if args.command in ("report", "pack", "unpack"):
        {"report": report, "pack": pack, "unpack": unpack}[args.command](args)
        return
    if args.frames <= 0 or args.frames % EVAL_INTERVAL:
        raise SystemExit(f"--frames must be a positive multiple of {EVAL_INTERVAL}, got {args.frames}")
    folder = run_dir(Path(args.out), args.impl, args.env, args.seed, args.tag)
    (run_ours if args.impl == "ours" else run_sb3)(args, folder)


if __name__ == "__main__":
    main()
