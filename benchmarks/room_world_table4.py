"""Table 4 of Kim et al. (NeurIPS 2021): rooms visited in Room World, policy entropy only vs the SAELBO.

    python benchmarks/room_world_table4.py --out /root/sweeps/room_world --parallel 2
    python benchmarks/room_world_table4.py --layout-only      # just the layout picture

Runs ``examples/room_world.py`` for every ``lambda_f`` and seed through the sweep runner (finished
runs are skipped, so an interrupted table resumes), adds the uniform-random policy (in groups of
``--episodes`` episodes, one group per seed, so its spread is comparable with the learners') and
the scripted expert, and writes ``benchmarks/results/room_world_table4/``: ``README.md`` (the table
with the command, machine, date and commit), ``layout.png`` and ``occupancy.png`` (where each
policy's evaluation episodes went, summed over seeds).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
from scipy import stats

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from sac_throughput import report_header  # noqa: E402

import torchrl_ndi.envs  # noqa: E402,F401  (registers Room World)
from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402
from torchrl_ndi.envs import ROOM_WORLD_ENV_LAYOUTS, ROOM_WORLD_ID, room_world_expert_actions, room_world_layout  # noqa: E402,E501
from torchrl_ndi.sweeps import SweepSpec, run_sweep  # noqa: E402

PAPER = {"random": "1.3 ± 0.3", 1.0: "1.5 ± 0.6", 0.1: "3.2 ± 0.9", 0.01: "6.7 ± 2.5", 0.0: "1.4 ± 0.4",
         "expert": "10 ± 0"}


def scripted_rooms(policy, episodes: int, seed: int, env_id: str = ROOM_WORLD_ID
                   ) -> tuple[list[int], list[int], list[dict[str, int]]]:
    """Rooms (start room counted), side rooms and the cell visits of each of ``episodes`` scripted episodes."""
    env, rng = gym.make(env_id), np.random.default_rng(seed)
    rooms, side, occupancies = [], [], []
    for _ in range(episodes):
        obs, info = env.reset(seed=int(rng.integers(2**31)))
        cells = [obs]
        truncated, t = False, 0
        while not truncated:
            obs, _, _, truncated, info = env.step(policy(t, rng))
            cells.append(obs)
            t += 1
        rooms.append(info["rooms_visited"])
        side.append(info["side_rooms_visited"])
        occupancy = {}
        for x, y in np.rint(np.array(cells)).astype(int):
            occupancy[f"{x},{y}"] = occupancy.get(f"{x},{y}", 0) + 1
        occupancies.append(occupancy)
    return rooms, side, occupancies


def merge_occupancy(occupancies: list[dict[str, int]]) -> dict[str, int]:
    """The cell visits of several episodes (or seeds) together."""
    total: dict[str, int] = {}
    for occupancy in occupancies:
        for cell, count in occupancy.items():
            total[cell] = total.get(cell, 0) + count
    return total


def _grid(layout: str, occupancy: dict[str, int] | None = None) -> tuple[np.ndarray, tuple[int, int, int, int]]:
    """A masked image of the layout (walls masked), or of an occupancy count on it."""
    cells, _, _ = room_world_layout(layout)
    xs, ys = zip(*cells)
    x0, y0 = min(xs), min(ys)
    img = np.full((max(ys) - y0 + 1, max(xs) - x0 + 1), np.nan)
    for (x, y), room in cells.items():
        img[y - y0, x - x0] = (occupancy or {}).get(f"{x},{y}", 0) if occupancy is not None else (room > 0) + (room == 0) * 2
    return img, (x0 - 0.5, max(xs) + 0.5, y0 - 0.5, max(ys) + 0.5)


def plot_layout(path: Path, layout: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells, start, _ = room_world_layout(layout)
    img, extent = _grid(layout)
    fig, ax = plt.subplots(figsize=(9, 3.2))
    ax.imshow(np.ma.masked_invalid(img), origin="lower", extent=extent, cmap="Pastel1_r", interpolation="nearest")
    for room in range(1, 11):
        rx, ry = zip(*[c for c, r in cells.items() if r == room])
        ax.text(np.mean(rx), np.mean(ry), str(room), ha="center", va="center", fontsize=9)
    ax.plot(*start, "rs", ms=7, label="start")
    where = "on a one-cell pathway (grey) to" if layout == "pathway" else "joined by a one-cell pathway (grey) through"
    ax.set_title(f"Room World ({layout}): the start room (red; the square is the start cell) {where}\n"
                 "ten 5 x 5 rooms; walls white", fontsize=10)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_occupancy(maps: dict[str, dict[str, int]], path: Path, layout: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(maps), 1, figsize=(9, 2.2 * len(maps)), squeeze=False)
    for ax, (label, occupancy) in zip(axes[:, 0], maps.items()):
        img, extent = _grid(layout, occupancy)
        total = np.nansum(img)
        im = ax.imshow(np.ma.masked_invalid(np.log10(1 + img)), origin="lower", extent=extent, cmap="viridis",
                       interpolation="nearest")
        ax.set_title(f"{label}: log10(1 + visits), {int(total)} cell visits", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
        fig.colorbar(im, ax=ax, fraction=0.02)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _summary(values: list[float]) -> str:
    return f"{np.mean(values):.2f} ± {np.std(values):.2f}"


def occupancy_entropy(occupancy: dict[str, int]) -> float:
    """Entropy (nats) of the empirical state occupancy (the cell-visit counts normalised), which the SAELBO bounds."""
    counts = np.array([c for c in occupancy.values() if c > 0], dtype=float)
    p = counts / counts.sum()
    return float(-(p * np.log(p)).sum())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="runs/sweeps/room_world")
    parser.add_argument("--lambdas", type=float, nargs="+", default=[0.0, 0.001, 0.01, 0.1, 1.0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--frames", type=int, default=20000)
    parser.add_argument("--critic", default=None, help="reward.critic (default: the config's, density_ratio)")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--parallel", type=int, default=1)
    parser.add_argument("--results", default=str(ROOT / "benchmarks" / "results" / "room_world_table4"))
    parser.add_argument("--env", default=ROOM_WORLD_ID, choices=list(ROOM_WORLD_ENV_LAYOUTS),
                        help="the Room World layout: v0 pathway (default), v1 chain")
    parser.add_argument("--layout-only", action="store_true", help="write layout.png and stop")
    args = parser.parse_args()
    results = Path(args.results)
    results.mkdir(parents=True, exist_ok=True)
    layout = ROOM_WORLD_ENV_LAYOUTS[args.env]
    plot_layout(results / "layout.png", layout)
    if args.layout_only:
        # the calibration of the layout: the uniform random policy over many episodes
        rooms, side, _ = scripted_rooms(lambda t, rng: int(rng.integers(4)), 4000, 0, args.env)
        groups = [float(np.mean(rooms[i::200])) for i in range(200)]
        _, _, lines = report_header(f"Room World ({layout} layout): the uniform random policy", "room_world_table4.py",
                                    threads=1)
        lines += ["", f"4000 episodes of 100 steps: {np.mean(rooms):.2f} rooms counting the start room "
                      f"(std over 200 groups of 20 episodes: {np.std(groups):.2f}), {np.mean(side):.2f} side rooms; "
                      "the paper's random row: 1.3 ± 0.3.", ""]
        atomic_write_text("\n".join(lines), results / "random_policy.md")
        print("\n".join(lines))
        return

    overrides = {"sac.total_frames": args.frames, "eval.episodes": args.episodes, "progress": False, "threads": 1}
    if args.critic is not None:
        overrides["reward.critic"] = args.critic
    spec = SweepSpec(name="room_world_table4", methods=["room_world"], envs=[args.env], seeds=args.seeds,
                     grid={"reward.lambda_f": args.lambdas}, overrides=overrides)
    outcomes = run_sweep(spec, args.out, parallel=args.parallel)
    failed = [o.run_id for o in outcomes if o.status == "failed"]
    if failed:
        sys.exit(f"runs failed: {failed}; see failed.json in their folders")

    rows, maps, per_lambda = [], {}, {}
    n_groups = len(args.seeds)
    rand_rooms, rand_side, rand_occ = scripted_rooms(lambda t, rng: int(rng.integers(4)), args.episodes * n_groups, 0,
                                                     args.env)
    groups = [float(np.mean(rand_rooms[i::n_groups])) for i in range(n_groups)]
    side_groups = [float(np.mean(rand_side[i::n_groups])) for i in range(n_groups)]
    rand_entropy = [occupancy_entropy(merge_occupancy(rand_occ[i::n_groups])) for i in range(n_groups)]
    rows.append(("random (uniform)", groups, side_groups, rand_entropy,
                 f"{n_groups} groups of {args.episodes} episodes", PAPER["random"]))
    maps["random (uniform)"] = merge_occupancy(rand_occ)
    for lam in args.lambdas:
        seeds, side, entropy, occupancies = [], [], [], []
        for run in spec.runs():
            if run.settings["reward.lambda_f"] != lam:
                continue
            result = json.loads((Path(args.out) / run.run_id / "results.json").read_text())
            seeds.append(result["rooms_visited_mean"])
            side.append(result["side_rooms_visited_mean"])
            entropy.append(occupancy_entropy(result["occupancy"]))
            occupancies.append(result["occupancy"])
        label = f"lambda_f = {lam:g}" + (" (policy entropy only)" if lam == 0 else " (SAELBO)")
        per_lambda[lam] = seeds
        rows.append((label, seeds, side, entropy, ", ".join(f"{v:.2f}" for v in seeds), PAPER.get(lam, "")))
        maps[label] = merge_occupancy(occupancies)
    expert_actions = room_world_expert_actions(layout)
    exp_rooms, exp_side, exp_occ = scripted_rooms(lambda t, rng: expert_actions[t] if t < len(expert_actions) else 0,
                                                  args.episodes, 0, args.env)
    rows.append(("expert (scripted, visits every room)", exp_rooms, exp_side,
                 [occupancy_entropy(merge_occupancy(exp_occ))],
                 f"{args.episodes} episodes", PAPER["expert"]))

    _, _, lines = report_header(f"Room World ({layout} layout), Table 4: rooms visited in 100 steps",
                                "room_world_table4.py", threads=1)
    lines += [
        "",
        f"Learners: discrete SAC (TorchRL `DiscreteSACLoss`, temperature fixed at 1), {args.frames} env steps, "
        f"seeds {args.seeds}, MI critic `{args.critic or 'density_ratio'}` (`examples/config/room_world.yaml`); "
        f"each seed's score is the mean over {args.episodes} episodes of the stochastic policy. Learner rows: mean "
        "± std over seeds; the random row: mean ± std over groups of as many episodes; the expert: over its "
        "episodes. Rooms count the start room, as the paper's random row (1.3) implies; the side-room column "
        "counts the ten others only (the paper's expert row, 10, counts those). Occupancy entropy: of the cell visits "
        f"of one seed's {args.episodes} episodes (for the random row, of each group), the quantity the SAELBO bounds; "
        "the rooms count rewards a policy that walks the chain's pathway through rooms in a line as much as one "
        "that spreads over them, the entropy does not.",
        "",
        "![layout](layout.png)",
        "",
        "| agent | rooms visited | side rooms | occupancy entropy (nats) | per seed / episodes | paper |",
        "|---|---|---|---|---|---|",
    ]
    for label, rooms, side, entropy, detail, paper in rows:
        lines.append(f"| {label} | {_summary(rooms)} | {_summary(side)} | {_summary(entropy)} | {detail} | {paper} |")
    base = per_lambda.get(0.0)
    if base and len(args.lambdas) > 1:
        best = max((lam for lam in args.lambdas if lam > 0), key=lambda lam: np.mean(per_lambda[lam]))
        t = stats.ttest_ind(per_lambda[best], base, equal_var=False)
        lines += ["", f"Best lambda_f = {best:g}: {np.mean(per_lambda[best]) / np.mean(base):.2f}x the rooms of "
                      f"lambda_f = 0 (the paper: 4.8x at 0.01); seed ranges [{min(per_lambda[best]):.2f}, "
                      f"{max(per_lambda[best]):.2f}] against [{min(base):.2f}, {max(base):.2f}]; Welch t = "
                      f"{t.statistic:.2f}, p = {t.pvalue:.3g}."]
        for lam in (lam for lam in args.lambdas if lam > best):
            t = stats.ttest_ind(per_lambda[lam], per_lambda[best], equal_var=False)
            lines += ["", f"lambda_f = {lam:g}, past the best: {np.mean(per_lambda[lam]):.2f} rooms (median "
                          f"{np.median(per_lambda[lam]):.2f}) against {np.mean(per_lambda[best]):.2f}; Welch t = "
                          f"{t.statistic:.2f}, p = {t.pvalue:.3g}."]
    plot_occupancy(maps, results / "occupancy.png", layout)
    lines += ["", "Where the evaluation episodes went (every seed's episodes together):", "",
              "![occupancy](occupancy.png)", ""]
    atomic_write_text("\n".join(lines) + "\n", results / "README.md")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
