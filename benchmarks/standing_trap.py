"""Where a density puts a learner's standing pose against a learner's forward-moving states.

Every NDI + MADE run on Hopper-v5 from one demonstration stood still (issue 15), and the EBM
rows that left the pose did so with a denoising fit. This script scores the *training* states
of two run folders of ``examples/ndi_sac.py``, read from their replay buffers (read-only: the
blocks their checkpoints list), under each run's own density and under fresh fits of MADE:

- ``--standing``: a run that stood (its last ``--rows`` training transitions, the policy with
  its exploration noise, as the reward saw them);
- ``--moving``: a run that moved forward (its last ``--rows`` training transitions whose forward
  velocity, observation coordinate ``--velocity-index``, exceeds ``--min-velocity``).

Each density's ``log q`` is placed in the expert's interquartile ranges (IQR) from the expert's
median, the linear shapes' ``z``: a reward teaches leaving the standing pose only where the
moving states score well above the standing ones. For a MADE density it also splits the
standing states' ``log q`` over its conditionals (which coordinates pay for standing) beside the
expert's pairs, with each conditional's standard deviation.

Usage::

    python benchmarks/standing_trap.py \\
        --standing /root/runs/ndi_hopper/<made row>/Hopper-v5/made_seed0 \\
        --moving /root/runs/ndi_hopper/<ebm row>/Hopper-v5/ebm_seed2 \\
        --out benchmarks/results/standing_trap.md
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.density import MADE, DensityModel
from torchrl_ndi.density.base import gaussian_log_prob
from torchrl_ndi.density.serialization import load_density
from torchrl_ndi.experts import expert_demonstrations
from torchrl_ndi.training import load_run_config

sys.path.insert(0, str(Path(__file__).resolve().parent))
from reward_policy_ranking import fit  # noqa: E402
from sac_throughput import report_header  # noqa: E402

#: fresh MADE fits: (label, keyword arguments of reward_policy_ranking.fit)
FITS = (
    ("MADE, the paper's 200 epochs", {}),
    ("MADE, 5 mixture components", {"num_components": 5}),
    ("MADE, 4000 epochs (16000 updates)", {"epochs": 4000}),
    ("MADE, 10 copies with noise 0.3 expert std", {"smoothing": 0.3}),
    ("MADE, without the first 50 steps", {"skip_first_steps": 50}),
    ("MADE, without the first 100 steps", {"skip_first_steps": 100}),
)


def training_rows(run_dir: Path) -> tuple[torch.Tensor, torch.Tensor]:
    """``(observation, action)`` of every row of a run's replay buffer, in storage order, from the block
    files its checkpoint lists; nothing is written (a live run's folder is safe to read)."""
    payload = torch.load(run_dir / "checkpoint.pt", map_location="cpu", weights_only=True)
    listing = payload["objects"].get("replay_buffer")
    if not isinstance(listing, dict) or "blocks" not in listing:
        raise ValueError(f"{run_dir}/checkpoint.pt lists no replay-buffer blocks (a light copy?): this script "
                         "needs the run's full folder.")
    blocks = [torch.load(run_dir / "replay_buffer" / b["file"], map_location="cpu", weights_only=True)
              for b in sorted(listing["blocks"], key=lambda b: b["index"])]
    return torch.cat([b["observation"] for b in blocks]), torch.cat([b["action"] for b in blocks])


def z_scores(density: DensityModel, demos, *sets) -> tuple[float, float, list[torch.Tensor]]:
    """The expert's median and IQR of ``log q``, and each set's ``log q`` in IQRs from that median."""
    with torch.no_grad():
        expert = density.log_prob(demos["observation"], demos["action"]).reshape(-1)
        median, iqr = float(expert.median()), float(expert.quantile(0.75) - expert.quantile(0.25))
        return median, iqr, [(density.log_prob(o, a).reshape(-1) - median) / iqr for o, a in sets]


def per_conditional(made: MADE, observation: torch.Tensor, action: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Median over pairs of each conditional's log-density, and of its (first component's) standard deviation."""
    with torch.no_grad():
        z = made.standardize(observation, action)
        mean, log_std, log_weight = made.conditionals(z)
        lp = torch.logsumexp(gaussian_log_prob(z.unsqueeze(-1), mean, log_std) + log_weight, dim=-1)
        return lp.median(0).values, log_std[..., 0].exp().median(0).values


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--standing", type=Path, required=True, help="a run folder whose learner stood still")
    p.add_argument("--moving", type=Path, required=True, help="a run folder whose learner moved forward")
    p.add_argument("--rows", type=int, default=5000, help="last training transitions of each run")
    p.add_argument("--velocity-index", type=int, default=5, help="the forward velocity's observation coordinate")
    p.add_argument("--min-velocity", type=float, default=1.0, help="moving: forward velocity above this")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    cfg = load_run_config(args.standing, resolve=True)
    env_id, seed = cfg["env"]["name"], cfg["seed"]
    demos = expert_demonstrations(env_id, seed=seed, **{**cfg["demonstrations"], "skip_first_steps": None})
    obs, act = training_rows(args.standing)
    standing = (obs[-args.rows:], act[-args.rows:])
    obs, act = training_rows(args.moving)
    forward = obs[:, args.velocity_index] > args.min_velocity
    moving = (obs[forward][-args.rows:], act[forward][-args.rows:])
    moving_cfg = load_run_config(args.moving, resolve=True)
    moving_demos = expert_demonstrations(env_id, seed=moving_cfg["seed"],
                                         **{**moving_cfg["demonstrations"], "skip_first_steps": None})
    # each run's own density against its own demonstration; the fresh fits against the standing run's
    own = {f"the standing run's own ({cfg['density']['model']}, seed {seed})":
           (load_density(args.standing / "density.pt").eval(), demos),
           f"the moving run's own ({moving_cfg['density']['model']}, seed {moving_cfg['seed']})":
           (load_density(args.moving / "density.pt").eval(), moving_demos)}
    rows, made_split = [], None
    for label, kwargs in [(label, None) for label in own] + list(FITS):
        started = time.perf_counter()
        density, reference = own[label] if kwargs is None else (fit(env_id, "made", seed, **kwargs)[0], demos)
        median, iqr, (z_stand, z_move) = z_scores(density, reference, standing, moving)
        rows.append(f"| {label} | {median:.2f} | {iqr:.2f} | {float(z_stand.median()):.2f} | "
                    f"{float(z_move.median()):.2f} | {float(z_move.quantile(0.25)):.2f} | "
                    f"{(float(z_move.median()) - float(z_stand.median())) * iqr:.1f} | {time.perf_counter() - started:.0f} |")
        if made_split is None and isinstance(density, MADE):
            made_split = (label, per_conditional(density, *standing),
                          per_conditional(density, demos["observation"], demos["action"]))
    _, _, header = report_header("A learner's standing pose against a learner's moving states, by density",
                                 "standing_trap.py", threads=1)
    lines = header + [
        "",
        f"{env_id}, {cfg['demonstrations']['num_trajectories']} demonstration(s); each run's own density is scored "
        f"against its run's demonstration, the fresh MADE fits (seed {seed}) against the standing run's, all of its "
        f"pairs, the first steps included. Standing: the last {standing[0].shape[0]} training transitions of "
        f"`{args.standing}`; moving: the last {moving[0].shape[0]} of `{args.moving}` with forward velocity "
        f"(coordinate {args.velocity_index}) above {args.min_velocity:g}. z: log q in the expert's IQRs from its "
        "median; gap: the moving states' median minus the standing states', in nats.",
        "",
        "| density | expert median log q | expert IQR | standing z, median | moving z, median | moving z, 25 % "
        "| gap, nats | seconds |",
        "|---|---|---|---|---|---|---|---|",
        *rows,
    ]
    if made_split is not None:
        label, (lp_s, sd_s), (lp_e, sd_e) = made_split
        dims = standing[0].shape[-1] + standing[1].shape[-1]
        lines += ["", f"{label}: each conditional's log-density (median over pairs, nats) and standard deviation "
                  "(in the expert's standard deviations), coordinates in MADE's order (observation, then action):", "",
                  "| | " + " | ".join(str(i) for i in range(dims)) + " | sum of the medians |",
                  "|---|" + "---|" * (dims + 1),
                  "| log-density, standing | " + " | ".join(f"{v:.1f}" for v in lp_s.tolist())
                  + f" | {float(lp_s.sum()):.1f} |",
                  "| log-density, expert | " + " | ".join(f"{v:.1f}" for v in lp_e.tolist())
                  + f" | {float(lp_e.sum()):.1f} |",
                  "| std, standing | " + " | ".join(f"{v:.2f}" for v in sd_s.tolist()) + " | |",
                  "| std, expert | " + " | ".join(f"{v:.2f}" for v in sd_e.tolist()) + " | |"]
    atomic_write_text("\n".join(lines) + "\n", args.out)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
