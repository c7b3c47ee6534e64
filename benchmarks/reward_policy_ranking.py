"""Does an imitation reward rank whole policies as the task's own return does?

A density reward can rank single state-action pairs well (``metrics.diagnose_reward``) and
still teach the wrong thing: what SAC maximises is the discounted return of a whole episode,
a fall included (the absorbing tail). This script rolls out a fixed population of policies on
a task with a shipped expert (the expert, the expert with action noise of several sizes, the
expert with random actions mixed in, a controller that stands still, random and zero actions),
scores every episode under each reward shape, and reports

- the discounted imitation value ``sum_t gamma^t r_t + [fell] gamma^T r_abs / (1 - gamma)``,
  the quantity SAC's critic estimates from the start state, per policy;
- the rank correlation (Spearman) of that value with the task's own return over episodes;
- whether standing still is worth more than the expert's noisy variants that move forward
  (the local optimum the Hopper runs of issue 15 ended in);
- with ``--lambda-f``, the same values with the SAELBO's MI reward ``lambda_f * r_f`` added to the
  default reward (robust shape, ``off_support`` absorbing reward), ``r_f`` computed on each policy's
  own transitions with that policy's pooled occupancy as the marginals (the paper's "current
  policy's state marginals"), for the fixed and the adaptive kernel critic: how large ``lambda_f``
  must be before the objective stops preferring standing still;
- with ``--occupancy-entropy``, the same with the state-occupancy entropy of NDI's objective measured by
  nearest neighbours (``OccupancyEntropyReward``) added, each policy's own pooled states its occupancy;
- the paper's literal protocol as the stable-baselines SAC it ran on sees it: ``log q`` floored, a
  fall's bootstrap masked (worth 0 forever, no absorbing state; column ``log/masked``).

Usage::

    python benchmarks/reward_policy_ranking.py --env Hopper-v5 --out benchmarks/results/reward_policy_ranking
    python benchmarks/reward_policy_ranking.py --model ebm --out benchmarks/results/reward_policy_ranking
    python benchmarks/reward_policy_ranking.py --smoothing 0.5 --out benchmarks/results/reward_policy_ranking
    python benchmarks/reward_policy_ranking.py --lambda-f 0.005 0.1 1 --out benchmarks/results/reward_policy_ranking
    python benchmarks/reward_policy_ranking.py --demos 25 --out benchmarks/results/reward_policy_ranking
    python benchmarks/reward_policy_ranking.py --occupancy-entropy 0.5 1 --out benchmarks/results/reward_policy_ranking
    python benchmarks/reward_policy_ranking.py --skip-first-steps 50 --occupancy-entropy 1 --out benchmarks/results/reward_policy_ranking
    python benchmarks/reward_policy_ranking.py --model ebm --epochs 4000 --seed 1 --out benchmarks/results/reward_policy_ranking
    python benchmarks/reward_policy_ranking.py --model ebm --epochs 4000 --dsm-noise 0.3 --out benchmarks/results/reward_policy_ranking

A seed other than 0 (the demonstration, the fit and the rollouts) is appended to the file name (``_seed1``).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from scipy.stats import spearmanr
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.data import perturb_pairs, random_policy_transitions
from torchrl_ndi.envs import make_env
from torchrl_ndi.experts import expert_demonstrations, load_expert_policy
from torchrl_ndi.training import fit_density, make_density_loss
from torchrl_ndi.transforms import (AdaptiveKernelCritic, DensityRewardShape, GaussianKernelCritic, MIReward,
                                   OccupancyEntropyReward, expert_log_probs)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sac_throughput import report_header  # noqa: E402

log = logging.getLogger("reward_policy_ranking")


def standing_action(obs, num_joints: int):
    """A joint-space PD controller that holds a hopping robot's joints at 0 (stands still; unclipped).

    Hopper's and Walker2d's observations hold the joint angles at ``[2, 2 + n)`` and their
    velocities in the last ``n`` entries; works on numpy arrays and torch tensors alike."""
    return -5.0 * obs[..., 2:2 + num_joints] - 0.3 * obs[..., -num_joints:]


def _policies(env: gym.Env, expert, rng: np.random.Generator) -> dict:
    """name -> a function obs -> action; joint-space PD 'stand' is for the hopping tasks."""
    low, high = env.action_space.low, env.action_space.high

    @torch.no_grad()
    def expert_action(obs):
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            td = expert(TensorDict({"observation": torch.as_tensor(obs, dtype=torch.float32)}, []))
        return td["action"].numpy()

    def noisy(sigma):
        return lambda obs: np.clip(expert_action(obs) + sigma * rng.standard_normal(low.shape), low, high)

    def mixed(p):
        return lambda obs: (rng.uniform(low, high) if rng.random() < p else expert_action(obs))

    def stand(obs, noise=0.0):
        return np.clip(standing_action(obs, low.shape[0]) + noise * rng.standard_normal(low.shape), low, high)

    pols = {"expert": expert_action}
    pols |= {f"expert+noise{s}": noisy(s) for s in (0.1, 0.3, 0.6, 1.0)}
    pols |= {f"expert+random{p}": mixed(p) for p in (0.2, 0.5)}
    if env.spec.id.split("-")[0] in ("Hopper", "Walker2d"):
        pols |= {"stand": stand, "stand+noise0.3": lambda obs: stand(obs, 0.3)}
    pols |= {"zero": lambda obs: np.zeros_like(low), "random": lambda obs: rng.uniform(low, high)}
    return pols


@torch.no_grad()
def _expert_actions(expert, obs: torch.Tensor) -> torch.Tensor:
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        return expert(TensorDict({"observation": obs}, [obs.shape[0]]))["action"]


def rollouts(env_id: str, episodes: int, seed: int, max_steps: int = 1000) -> list[dict]:
    env = gym.make(env_id)
    expert = load_expert_policy(env_id)
    rng = np.random.default_rng(seed)
    out = []
    for name, pol in _policies(env, expert, rng).items():
        for ep in range(episodes):
            obs, _ = env.reset(seed=seed + ep)
            o, a, nxt, ret, fell = [], [], [], 0.0, False
            for _ in range(max_steps):
                act = np.asarray(pol(obs), dtype=np.float32)
                o.append(obs.astype(np.float32))
                a.append(act)
                obs, r, term, trunc, _ = env.step(act)
                nxt.append(obs.astype(np.float32))
                ret += float(r)
                if term or trunc:
                    fell = bool(term)
                    break
            o = torch.as_tensor(np.stack(o))
            out.append({"policy": name, "episode": ep, "return": ret, "length": len(o), "fell": fell,
                        "obs": o, "next_obs": torch.as_tensor(np.stack(nxt)), "action": torch.as_tensor(np.stack(a)), "expert_action": _expert_actions(expert, o)})
        log.info("%s: return %.0f", name, np.mean([e["return"] for e in out if e["policy"] == name]))
    return out


def fit(env_id: str, model: str, seed: int, smoothing: float = 0.0, copies: int = 10, epochs: int = 200,
        num_demos: int = 1, dsm_noise: float | None = None, skip_first_steps: int = 0, num_components: int = 1):
    """The density of ``num_demos`` demonstrations (the paper's Tables 2 and 8: 1; Tables 5, 7 and 9:
    25); ``smoothing > 0`` fits it to ``copies`` noisy copies of the pairs (noise in expert stds,
    :func:`~torchrl_ndi.data.perturb_pairs`): a kernel-smoothed density; ``dsm_noise`` fits the EBM by
    denoising score matching at that noise (expert stds; ``density.dsm_noise`` of the examples);
    ``skip_first_steps`` drops each demonstration's first steps (``demonstrations.skip_first_steps``)."""
    demos = expert_demonstrations(env_id, num_trajectories=num_demos, seed=seed, skip_first_steps=skip_first_steps)
    obs_dim, act_dim = demos["observation"].shape[-1], demos["action"].shape[-1]
    train = demos.select("observation", "action")
    if smoothing > 0:
        g = torch.Generator().manual_seed(seed)
        pairs = [perturb_pairs(demos["observation"], demos["action"], smoothing, generator=g,
                               action_low=-torch.ones(act_dim), action_high=torch.ones(act_dim))
                 for _ in range(copies)]
        train = TensorDict(observation=torch.cat([o for o, _ in pairs]), action=torch.cat([a for _, a in pairs]),
                           batch_size=[copies * demos.numel()])
    torch.manual_seed(seed)
    loss = make_density_loss(model, obs_dim, act_dim, dsm_noise=dsm_noise,
                             num_components=num_components)  # 256 x 256, spectral norm
    # the same number of gradient steps as on the plain pairs
    result = fit_density(loss, train, epochs=epochs // (copies if smoothing > 0 else 1), batch_size=256, lr=1e-4,
                         validation_fraction=0.1, seed=seed, progress=False)
    return loss.density.eval(), demos, result


def _fit_summary(result) -> str:
    """The density fit's validation loss after the paper's 200 epochs and at its end, and the epoch kept."""
    v = result.validation_loss
    at_200 = f"{v[199]:.2f} after 200 epochs, " if len(v) > 200 else ""
    return f"; validation loss {at_200}{v[-1]:.2f} after {len(v)}, epoch {result.best_epoch + 1} kept"


#: the library's default reward (robust shape, off_support absorbing reward), to which the MI term is added
DEFAULT_SHAPE = "robust/off_support"
#: the paper's literal protocol: log q floored, a fall's bootstrap masked (no absorbing state)
MASKED_SHAPE = "log/masked"


@dataclasses.dataclass(frozen=True)
class Column:
    """One value column: a reward shape, whether a fall's tail is masked (worth 0, the paper's literal
    protocol) instead of the shape's absorbing reward, and the MI term added to it, if any."""

    shape: DensityRewardShape
    masked: bool = False
    critic: str | None = None
    lambda_f: float = 0.0
    entropy: float = 0.0


def shapes(density, demos, random_transitions) -> dict[str, Column]:
    out = {}
    for kind in ("robust", "log"):
        for absorbing in ("floor", "perturbed"):
            out[f"{kind}/{absorbing}"] = Column(DensityRewardShape.from_demonstrations(
                density, demos, kind=kind, absorbing=absorbing, seed=0))
    for kind in ("log_standardized", "log_soft_floor"):
        out[f"{kind}/off_support"] = Column(DensityRewardShape.from_demonstrations(
            density, demos, kind=kind, absorbing="off_support", random_transitions=random_transitions, seed=0))
    out[DEFAULT_SHAPE] = Column(DensityRewardShape.from_demonstrations(
        density, demos, absorbing="off_support", random_transitions=random_transitions, seed=0))
    out[MASKED_SHAPE] = Column(out["log/floor"].shape, masked=True)
    return out


#: MI critics: the library's fixed and adaptive kernels (states in the marginals' own units), and the
#: fixed kernel with states in the expert's units (``standardization="critic"``), which sees how far a
#: policy's occupancy spreads in absolute terms where the marginals' units make the estimate scale-free
MI_CRITICS = ("fixed", "adaptive", "fixed-expert-units")


def mi_terms(eps: list[dict], critic_kind: str, obs_dim: int, gamma: float, marginal_samples: int,
             seed: int, expert_states: torch.Tensor | None = None) -> list[torch.Tensor]:
    """``r_f`` (``lambda_f = 1``) of every episode's transitions, the marginals drawn from the
    pooled transitions of the episode's own policy (its occupancy), ``marginal_samples`` of them;
    ``fixed-expert-units`` standardises states by ``expert_states``."""
    g = torch.Generator().manual_seed(seed)
    out: list[torch.Tensor | None] = [None] * len(eps)
    for name in dict.fromkeys(e["policy"] for e in eps):
        idx = [i for i, e in enumerate(eps) if e["policy"] == name]
        pooled_s = torch.cat([eps[i]["obs"] for i in idx])
        pooled_n = torch.cat([eps[i]["next_obs"] for i in idx])
        pick = torch.randperm(pooled_s.shape[0], generator=g)[:marginal_samples]
        critic = AdaptiveKernelCritic(obs_dim) if critic_kind == "adaptive" else GaussianKernelCritic(obs_dim)
        if critic_kind == "fixed-expert-units":
            critic.fit_standardization(expert_states)
        mi = MIReward(critic, lambda_f=1.0, gamma=gamma,
                      standardization="critic" if critic_kind == "fixed-expert-units" else "auto")
        for i in idx:
            out[i] = mi.reward(eps[i]["obs"], eps[i]["next_obs"], marginal_states=pooled_s[pick],
                               marginal_next_states=pooled_n[pick]).reshape(-1)
    return out


#: the shapes to which --occupancy-entropy columns add the measured occupancy entropy
ENTROPY_SHAPES = (DEFAULT_SHAPE, "log_standardized/off_support", "log_soft_floor/off_support")


def entropy_terms(eps: list[dict], expert_states: torch.Tensor, seed: int) -> list[torch.Tensor]:
    """The occupancy entropy's per-state term in nats (weight 1, unit 1) of every episode's next states, the
    occupancy being the pooled next states of the episode's own policy (``OccupancyEntropyReward.reward``)."""
    torch.manual_seed(seed)
    term = OccupancyEntropyReward(expert_states.shape[-1]).fit_expert(expert_states, seed=seed)
    out: list[torch.Tensor | None] = [None] * len(eps)
    for name in dict.fromkeys(e["policy"] for e in eps):
        idx = [i for i, e in enumerate(eps) if e["policy"] == name]
        pooled = torch.cat([eps[i]["next_obs"] for i in idx])
        for i in idx:
            out[i] = term.reward(eps[i]["next_obs"], occupancy_states=pooled).reshape(-1)
    return out


def value(r: torch.Tensor, fell: bool, absorbing: float, gamma: float) -> float:
    disc = gamma ** torch.arange(r.numel(), dtype=torch.float64)
    v = float((disc * r.double()).sum())
    if fell:
        v += gamma ** r.numel() * absorbing / (1 - gamma)
    return v


def _value_table(rows: dict, names: list[str], policies: list[str], eps: list[dict], *,
                 expert_actions: bool = False, mi: dict | None = None,
                 entropy: list[torch.Tensor] | None = None) -> list[str]:
    """One markdown row per policy: its episodes' medians of return, length, falls and each value."""
    extra = ["robust, expert actions (per step)"] if expert_actions else [f"r_f {c} (per step)" for c in mi or {}]
    extra += ["entropy term, nats per step"] if entropy is not None else []
    lines = ["| policy | task return | length | fell | " + " | ".join(f"{s} value (per step)" for s in names)
             + "".join(f" | {x}" for x in extra) + " |",
             "|---|---|---|---|" + "---|" * (len(names) + len(extra))]
    for name in policies:
        idx = [i for i, e in enumerate(eps) if e["policy"] == name]
        cells = [f"{np.median([rows[s]['values'][i] for i in idx]):.0f} ({np.median([rows[s]['step'][i] for i in idx]):.2f})"
                 for s in names]
        if expert_actions:
            cells.append(f"{np.median([rows['robust/floor']['step_expert_action'][i] for i in idx]):.2f}")
        cells += [f"{np.median([float(mi[c][i].mean()) for i in idx]):.2f}" for c in mi or {}]
        cells += [f"{np.median([float(entropy[i].mean()) for i in idx]):.2f}"] if entropy is not None else []
        lines.append(f"| {name} | {np.median([eps[i]['return'] for i in idx]):.0f} | "
                     f"{np.median([eps[i]['length'] for i in idx]):.0f} | {sum(eps[i]['fell'] for i in idx)}/{len(idx)} | "
                     + " | ".join(cells) + " |")
    return lines


def _log_q_table(log_q: list[torch.Tensor], expert_log_q: torch.Tensor, policies: list[str],
                 eps: list[dict]) -> list[str]:
    """Where each policy's pairs sit in ``log q`` against the expert's own pairs: quantiles of ``log q``
    minus the expert's median, in units of the expert's interquartile range, and the share of pairs
    above the expert's 99 % quantile (a density that scores pairs the expert never visits above every
    expert pair has a spurious mode there, which a reward saturating at the expert's level ignores)."""
    q = torch.quantile(expert_log_q.double(), torch.tensor([0.25, 0.5, 0.75, 0.99], dtype=torch.float64))
    iqr = max(float(q[2] - q[0]), 1e-6)
    lines = [f"`log q` of each policy's pairs against the expert's: (log q - expert median) / expert IQR "
             f"(median {float(q[1]):.1f}, IQR {iqr:.2f} nats), pooled over the policy's episodes.", "",
             "| policy | 10 % | 50 % | 90 % | share above the expert's 99 % |", "|---|---|---|---|---|"]
    for name in policies:
        x = torch.cat([log_q[i].double() for i, e in enumerate(eps) if e["policy"] == name])
        z = torch.quantile((x - q[1]) / iqr, torch.tensor([0.1, 0.5, 0.9], dtype=torch.float64))
        lines.append(f"| {name} | {z[0]:.1f} | {z[1]:.1f} | {z[2]:.1f} | {float((x > q[3]).double().mean()):.3f} |")
    return lines


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--env", default="Hopper-v5")
    p.add_argument("--model", default="made", choices=["made", "ebm"])
    p.add_argument("--episodes", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--epochs", type=int, default=200, help="the density's training epochs (the paper's: 200)")
    p.add_argument("--demos", type=int, default=1,
                   help="demonstrations the density is fitted to (the paper's Table 9 and Table 7: 25)")
    p.add_argument("--dsm-noise", type=float, default=None,
                   help="EBM only: fit by denoising score matching at this noise, in expert stds (default: sliced)")
    p.add_argument("--skip-first-steps", type=int, default=0,
                   help="drop each demonstration's first steps (its way out of the reset state) before the fit")
    p.add_argument("--smoothing", type=float, default=0.0,
                   help="fit the density to noisy copies of the pairs (noise in expert stds); 0 = the pairs")
    p.add_argument("--lambda-f", type=float, nargs="*", default=[],
                   help="add the SAELBO's MI reward at these weights (fixed and adaptive critics) to the default reward")
    p.add_argument("--mi-critics", nargs="+", default=list(MI_CRITICS[:2]), choices=MI_CRITICS,
                   help="the MI critics of the --lambda-f columns")
    p.add_argument("--marginal-samples", type=int, default=1000,
                   help="transitions of a policy's pooled occupancy that stand for its marginals in r_f")
    p.add_argument("--occupancy-entropy", type=float, nargs="*", default=[],
                   help="add the occupancy entropy measured by nearest neighbours at these weights (nats against "
                        "log q's) to the shapes " + ", ".join(ENTROPY_SHAPES))
    p.add_argument("--tag", default="", help="appended to the result's file name (a second set of weights, say)")
    p.add_argument("--out", type=Path, required=True)
    args = p.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    torch.set_num_threads(1)
    density, demos, fit_result = fit(args.env, args.model, args.seed, args.smoothing, epochs=args.epochs,
                                      num_demos=args.demos, dsm_noise=args.dsm_noise,
                                      skip_first_steps=args.skip_first_steps)
    eps = rollouts(args.env, args.episodes, 1000 + args.seed)
    random_transitions = random_policy_transitions(make_env(args.env), seed=args.seed)
    rows = {}
    with torch.no_grad():
        log_q = [density.log_prob(e["obs"], e["action"]).reshape(-1) for e in eps]
        log_q_expert_action = [density.log_prob(e["obs"], e["expert_action"]).reshape(-1) for e in eps]
    all_shapes = shapes(density, demos, random_transitions)
    mi = {c: mi_terms(eps, c, demos["observation"].shape[-1], args.gamma, args.marginal_samples, args.seed,
                      expert_states=demos["observation"])
          for c in (args.mi_critics if args.lambda_f else ())}
    for critic, lam in ((c, lam) for c in mi for lam in args.lambda_f):
        all_shapes[f"{DEFAULT_SHAPE}+{critic} MI {lam:g}"] = Column(all_shapes[DEFAULT_SHAPE].shape, critic=critic,
                                                                    lambda_f=lam)
    ent = entropy_terms(eps, demos["observation"], args.seed) if args.occupancy_entropy else None
    for sname, w in ((s, w) for w in args.occupancy_entropy for s in ENTROPY_SHAPES):
        all_shapes[f"{sname}+entropy {w:g}"] = dataclasses.replace(all_shapes[sname], entropy=w)
    for sname, col in all_shapes.items():
        shape = col.shape
        r_eps = [shape(lq) + (col.lambda_f * mi[col.critic][i] if col.critic else 0.0)
                 + (col.entropy * shape.reward_per_nat * ent[i] if col.entropy else 0.0) for i, lq in enumerate(log_q)]
        tail = 0.0 if col.masked else shape.absorbing
        vals = [value(r, e["fell"], tail, args.gamma) for r, e in zip(r_eps, eps)]
        step = [float(r.mean()) for r in r_eps]
        rho = spearmanr([e["return"] for e in eps], vals).statistic
        step_ea = [float(shape(lq).mean()) for lq in log_q_expert_action]
        r_random = torch.cat([r for r, e in zip(r_eps, eps) if e["policy"] == "random"])
        rows[sname] = {"spearman": float(rho), "values": vals, "step": step, "step_expert_action": step_ea,
                       "random_at_floor": float((r_random <= shape.floor).double().mean()),
                       "shape": dataclasses.asdict(shape)}
    policies = list(dict.fromkeys(e["policy"] for e in eps))
    _, _, header = report_header("Imitation value of whole policies against the task's return",
                                 "reward_policy_ranking.py", threads=1)
    base = [s for s in rows if "MI" not in s and "entropy" not in s]
    lines = header + ["",
             f"{args.env}, density {args.model} on {args.demos} demonstration{'s' if args.demos > 1 else ''} (seed {args.seed}"
             + (f", fitted to 10 copies with noise {args.smoothing} expert std" if args.smoothing else "")
             + (f", denoising score matching at {args.dsm_noise:g} expert std" if args.dsm_noise else "")
             + (f", {args.epochs} epochs" if args.epochs != 200 else "")
             + (f", without each demonstration's first {args.skip_first_steps} steps" if args.skip_first_steps else "")
             + _fit_summary(fit_result)
             + f"), {args.episodes} episodes per policy, gamma {args.gamma}. Value: discounted imitation return "
             "from the start state, the fall's absorbing tail included (`log/masked`: the paper's literal "
             "protocol, the fall's bootstrap masked, no tail). Per step: mean reward per transition. "
             "Expert actions: the robust reward per step of the visited states with the expert's own action.", ""]
    lines += _value_table(rows, base, policies, eps, expert_actions=True)
    lines += [""] + _log_q_table(log_q, expert_log_probs(density, demos), policies, eps)
    if mi:
        lines += ["", f"With the SAELBO's MI reward: the default reward ({DEFAULT_SHAPE}) plus `lambda_f * r_f`, "
                  f"`r_f` on each policy's own transitions, its marginals {args.marginal_samples} transitions of "
                  "the policy's pooled episodes; `r_f` per step is its mean over the policy's transitions "
                  "(lambda_f = 1).", ""]
        lines += _value_table(rows, [s for s in rows if "MI" in s], policies, eps, mi=mi)
    if ent is not None:
        lines += ["", "With the occupancy entropy measured (`OccupancyEntropyReward`: 5-nearest-neighbour distances "
                  "among 1000 of the policy's pooled next states, in expert stds, 0 at the expert's spread) added "
                  "at weight w, in nats against log q's, converted to each shape's units by its `reward_per_nat`; "
                  "the last column is the term per step in nats (w = 1).", ""]
        lines += _value_table(rows, [s for s in rows if "entropy" in s], policies, eps, entropy=ent)
    lines += ["", "Medians over episodes. Spearman rank correlation of value with task return, all episodes:", ""]
    lines += [f"- {s}: {r['spearman']:.3f}" for s, r in rows.items()]
    lines += ["", "Share of the random policy's pairs on each reward's floor (where it has no slope):", ""]
    lines += [f"- {s}: {r['random_at_floor']:.3f}" for s, r in rows.items() if s in base]
    lines += ["", "Policies ranked by median value (best first):", ""]
    for sname, r in rows.items():
        med = {n: np.median([r["values"][i] for i, e in enumerate(eps) if e["policy"] == n]) for n in policies}
        lines.append(f"- {sname}: " + " > ".join(sorted(med, key=med.get, reverse=True)))
    args.out.mkdir(parents=True, exist_ok=True)
    name = (f"{args.env}_{args.model}" + (f"_demos{args.demos}" if args.demos != 1 else "")
            + (f"_smoothing{args.smoothing}" if args.smoothing else "")
            + (f"_dsm{args.dsm_noise:g}" if args.dsm_noise else "")
            + (f"_epochs{args.epochs}" if args.epochs != 200 else "")
            + (f"_skip{args.skip_first_steps}" if args.skip_first_steps else "")
            + (f"_seed{args.seed}" if args.seed else "")
            + ("_saelbo" if args.lambda_f else "")
            + ("_entropy" if args.occupancy_entropy else "")
            + ("_" + "_".join(args.mi_critics) if args.lambda_f and args.mi_critics != list(MI_CRITICS[:2]) else "")
            + (f"_{args.tag}" if args.tag else ""))
    atomic_write_text("\n".join(lines) + "\n", args.out / f"{name}.md")
    atomic_write_text(json.dumps({"episodes": [{k: v for k, v in e.items() if k not in ("obs", "next_obs", "action", "expert_action")}
                                               for e in eps],
                                  "mi_per_step": {c: [float(t.mean()) for t in v] for c, v in mi.items()},
                                  "shapes": {s: {k: v for k, v in r.items()} for s, r in rows.items()}}, indent=1),
                      args.out / f"{name}.json")
    log.info("\n".join(lines))


if __name__ == "__main__":
    main()
