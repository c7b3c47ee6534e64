"""NDI on a MuJoCo task from one demonstration: plain NDI and its accelerations, curves committed.

Issue 15 asks NDI+MADE and NDI+EBM on Hopper-v5 (1 demonstration, 3 seeds) to reach 0.9
normalised score; the accelerations that stay within NDI's objective (BC pretraining, Table 8;
expert replay, ``expert_replay.fraction``) are reported as their own rows. Each run is
``examples/ndi_sac.py`` with the overrides of its row; this script writes their commands, and
``report`` copies the run folders' evaluation curves (and a finished run's final evaluation,
``final_evaluation.json``) into the results folder (so they survive the machine), then writes
the return and normalised-score table, the steps to 0.9 beside the paper's Table 9, and a plot::

    python benchmarks/ndi_hopper.py command --variant expert-replay --seed 0 --out /root/runs/ndi_hopper
    python benchmarks/ndi_hopper.py command --variant expert-replay+off-support-relative+lockstep --seed 0 1 2 \\
        --threads 2 --out /root/runs/ndi_hopper
    python benchmarks/ndi_hopper.py report /root/runs/ndi_hopper --results benchmarks/results/ndi_hopper
    python benchmarks/ndi_hopper.py pack /root/runs/ndi_hopper     # light copies to commit, session's end
    python benchmarks/ndi_hopper.py unpack /root/runs/ndi_hopper   # next session: back, then rerun the commands

A run folder is ``OUT/<variant>/<env>/<model>_seed<N>`` (the example's own layout under
``logger.log_dir=OUT logger.exp_name=<variant>``). Runs that stopped early are reported as far
as they got; the table says so. The table reads the curves already committed under
``--results`` too, so runs of earlier sessions stay in it after their folders are gone.
"""
from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from pathlib import Path
from typing import NamedTuple

import gymnasium as gym

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from committed_curves import copy_run_curves, read_curve  # noqa: E402
from sac_throughput import report_header  # noqa: E402

from torchrl_ndi.atomic_io import atomic_write_text  # noqa: E402
from torchrl_ndi.experts import reference_returns  # noqa: E402
from torchrl_ndi.metrics import evaluations_held, steps_to_threshold  # noqa: E402
from torchrl_ndi.sweeps.report import read_scalar_csv  # noqa: E402
from torchrl_ndi.sweeps.runner import read_final_result  # noqa: E402
from torchrl_ndi.training import (checkpoint_frames, load_run_config, lockstep_seed_dirs, pack_run,  # noqa: E402
                                  register_lockstep_resolver, unpack_runs)

#: A finished run's final evaluation, copied beside its curves by ``report``.
FINAL_EVALUATION = "final_evaluation.json"
#: The oracle's committed curves: ``<env>/ours/seed<N>/eval/return.csv`` (``benchmarks/learner_vs_sb3.py``).
ORACLE_CURVES = ROOT / "benchmarks" / "results" / "learner_vs_sb3" / "curves"
#: Row-name parts that mark an acceleration (a row of its own, never compared as plain NDI).
ACCELERATIONS = ("expert-replay", "bc-pretrain")
#: Where ``pack`` keeps the runs' light copies (committed; ``unpack`` puts them back).
LIGHT = ROOT / "benchmarks" / "checkpoints" / "ndi_hopper"
#: The rows: plain NDI first, then each acceleration on its own.
VARIANTS: dict[str, list[str]] = {
    "plain": [],
    "expert-replay": ["expert_replay.fraction=0.5"],
    "bc-pretrain": ["bc_pretrain.epochs=100"],
    "expert-replay+bc-pretrain": ["expert_replay.fraction=0.5", "bc_pretrain.epochs=100"],
    "expert-replay+absorbing-perturbed": ["expert_replay.fraction=0.5", "reward.absorbing_reward=perturbed"],
    "absorbing-perturbed": ["reward.absorbing_reward=perturbed"],
    "expert-replay+critic-layer-norm": ["expert_replay.fraction=0.5", "sac.critic_layer_norm=true"],
    # plain NDI with the defaults of 2026-12-18 spelled out, so later default changes do not relabel it:
    # the off_support absorbing reward in relative form (the spread and the truncated MI critic have
    # no switch here; they are the defaults since commits 2569d49 and d07e81f)
    "off-support-relative": ["reward.absorbing_reward=off_support", "reward.absorbing_relative=true"],
    "expert-replay+off-support-relative": ["expert_replay.fraction=0.5", "reward.absorbing_reward=off_support",
                                           "reward.absorbing_relative=true"],
}
# Table 7's too-large MI weight on the row above: lambda_f = 0.1 instead of the paper's 0.005
VARIANTS["expert-replay+off-support-relative+lambda-f-0.1"] = [*VARIANTS["expert-replay+off-support-relative"],
                                                               "reward.lambda_f=0.1"]
# the same two weights with the MI critic at the NWJ optimum of the policy's recent transitions
# (AdaptiveKernelCritic; benchmarks/results/mi_scale.md: its r_f spans about 7x the fixed kernel's)
VARIANTS["expert-replay+off-support-relative+adaptive-critic"] = [*VARIANTS["expert-replay+off-support-relative"],
                                                                  "reward.critic=adaptive"]
VARIANTS["expert-replay+off-support-relative+adaptive-critic+lambda-f-0.1"] = [
    *VARIANTS["expert-replay+off-support-relative+adaptive-critic"], "reward.lambda_f=0.1"]
# plain NDI (no acceleration) with the tight MI critic at Table 7's too-large weight: the weight at which
# the SAELBO stops ranking standing still above imperfect hopping (reward_policy_ranking.py --lambda-f,
# benchmarks/results/reward_policy_ranking/Hopper-v5_made_saelbo.md)
VARIANTS["off-support-relative+adaptive-critic+lambda-f-0.1"] = [*VARIANTS["off-support-relative"],
                                                                 "reward.critic=adaptive", "reward.lambda_f=0.1"]
# plain NDI with the fixed kernel critic measuring states in the expert's units, which sees a standing
# policy's collapse in absolute terms (reward.mi_standardization=critic), at the weight from which the whole-policy
# ranking puts every noisy hopper above standing still and keeps the expert first (0.2;
# benchmarks/results/reward_policy_ranking/Hopper-v5_made_saelbo_fixed-expert-units_weights.md)
VARIANTS["off-support-relative+expert-units-mi+lambda-f-0.2"] = [*VARIANTS["off-support-relative"],
                                                                  "reward.mi_standardization=critic",
                                                                  "reward.lambda_f=0.2"]
# the paper's Table 9 and Table 7 protocol, 25 demonstrations, with the default (robust) reward and with the
# paper's literal log q (its floor at the expert's 1 % quantile minus 20 nats) in the expert's spread from its
# median (reward.shape=log_standardized: the same ranking, rewards of order 1): with the EBM fitted to 25, the
# whole-policy ranking puts standing still below four of the five noisy hoppers under log q and above all five
# under the robust shape (benchmarks/results/reward_policy_ranking/Hopper-v5_ebm_demos25.md)
VARIANTS["demos-25+off-support-relative"] = ["demonstrations.num_trajectories=25", *VARIANTS["off-support-relative"]]
VARIANTS["demos-25+log-standardized+off-support-relative"] = [*VARIANTS["demos-25+off-support-relative"],
                                                               "reward.shape=log_standardized"]
# the 25-demonstration row with the energy model fitted by denoising score matching at 0.3 expert stds: fitted by
# sliced score matching to 25 demonstrations, gradient ascent within 1 expert std of the expert's pairs still reached 33
# spreads above the expert's median (benchmarks/results/ebm_peaks_demos25_seed0.md), and from 70k on 54-75 % of that
# run's evaluated pairs were above the expert's highest log q (eval/share_above_expert_max.csv)
VARIANTS["demos-25+dsm-0.3+off-support-relative"] = [*VARIANTS["demos-25+off-support-relative"], "density.dsm_noise=0.3"]
# plain NDI from one demonstration with the density fitted 20 times longer (16000 updates, 4000 epochs of one
# 1000-step demonstration, about what the paper's 200 epochs are on 25): the EBM fitted so puts the standing pose
# 7.6 of the expert's IQRs below its median, and the whole-policy ranking puts the noisy hoppers above standing
# under floored log q (here in the expert's spread, as above) and, in one of two fits, two of them under the
# robust shape too
# (benchmarks/results/reward_policy_ranking/Hopper-v5_ebm_epochs4000.md)
VARIANTS["fit-16k-updates+off-support-relative"] = ["density.min_updates=16000", *VARIANTS["off-support-relative"]]
VARIANTS["fit-16k-updates+log-standardized+off-support-relative"] = [
    *VARIANTS["fit-16k-updates+off-support-relative"], "reward.shape=log_standardized"]
# the same fit with floored log q's floor turned into a slope (reward.shape=log_soft_floor): the floored run above
# stood near the floor (a random policy's pairs: 24 % on it), with nothing pointing back to the expert's states;
# above the floor the soft floor is the same reward, below it ROBUST's -log slope
VARIANTS["fit-16k-updates+log-soft-floor+off-support-relative"] = [
    *VARIANTS["fit-16k-updates+off-support-relative"], "reward.shape=log_soft_floor"]
# the soft floor capped at the expert's 99 % quantile (reward.ceiling_quantile=0.99): the soft-floor runs of seeds 1
# and 2 fell after about 110 steps at every evaluation from 20k on, their last 20 steps before a fall at 8-45 spreads
# above the expert's median where the expert's highest pair is 0.72 (the EBM's unnormalised log q off the support;
# docs/source/results.rst); capped, such pairs earn what the expert's own high pairs do
VARIANTS["fit-16k-updates+log-soft-floor+ceiling+off-support-relative"] = [
    *VARIANTS["fit-16k-updates+log-soft-floor+off-support-relative"], "reward.ceiling_quantile=0.99"]
# that row with the energy model fitted by denoising score matching at 0.3 expert stds instead of sliced score
# matching: capped, seeds 1 and 2 still lived 130-270 steps at -6 to -2 spreads a step and never hopped to 300k; gradient
# ascent on the sliced fit's log q found peaks far above the expert's highest pair within 1 expert std of its pairs, the
# denoising fit's stayed near it (benchmarks/results/ebm_peaks_seed{0,1,2}.md)
VARIANTS["fit-16k-updates+dsm-0.3+log-soft-floor+ceiling+off-support-relative"] = [
    *VARIANTS["fit-16k-updates+log-soft-floor+ceiling+off-support-relative"], "density.dsm_noise=0.3"]
# that row at a longer horizon (sac.gamma=0.995 instead of SAC's 0.99): its seed-2 critic foresaw every fall, and at
# 0.99 a fall after 226 steps gave up 10 % of the start's value while the steps before it paid more than the
# episode's mean (benchmarks/results/value_along_episode/); a copy resumed at 0.995 from 270k lived 240-291 steps
# against the row's 239-244 before its critic caught up: this row runs the horizon from the start
VARIANTS["fit-16k-updates+dsm-0.3+log-soft-floor+ceiling+off-support-relative+gamma-0.995"] = [
    *VARIANTS["fit-16k-updates+dsm-0.3+log-soft-floor+ceiling+off-support-relative"], "sac.gamma=0.995"]
# the capped soft floor with MADE at its default fit (the paper's 200 epochs; MADE's maximum-likelihood fit needs no
# 16k updates, and its log q is normalised: the ascent stayed 0.35 spreads above its expert's highest pair,
# benchmarks/results/ebm_peaks_seed0.md): every MADE row so far used the robust shape, which saturates above the
# expert's median and pays a standing hopper -log(1 + |z|) instead of the soft floor's -|z|, and stood still
VARIANTS["log-soft-floor+ceiling+off-support-relative"] = [
    *VARIANTS["off-support-relative"], "reward.shape=log_soft_floor", "reward.ceiling_quantile=0.99"]
# plain NDI with the state-occupancy entropy of NDI's objective measured by nearest neighbours
# (reward.occupancy_entropy=1: the objective's weight, nats against log q's) beside the SAELBO: with it the
# whole-policy ranking of MADE's 200-epoch fit, the deepest trap measured, puts four of the five noisy hoppers
# above a standing controller with action noise and all five above one without (without the term: none)
# (benchmarks/results/reward_policy_ranking/Hopper-v5_made_entropy.md)
VARIANTS["off-support-relative+occupancy-entropy"] = [*VARIANTS["off-support-relative"], "reward.occupancy_entropy=1.0"]
# the soft-floor row with that entropy term: on the EBM's 4000-epoch fit (seed 1) the whole-policy ranking puts four
# of the five noisy hoppers above standing still with it, three without
# (benchmarks/results/reward_policy_ranking/Hopper-v5_ebm_epochs4000_seed1_entropy.md); first run on the seed whose
# soft-floor run fell to about 250 and stayed there
VARIANTS["fit-16k-updates+log-soft-floor+off-support-relative+occupancy-entropy"] = [
    *VARIANTS["fit-16k-updates+log-soft-floor+off-support-relative"], "reward.occupancy_entropy=1.0"]
# the denoising row with that entropy term: its seeds stood (seed 0, to 140k), fell after 150-280 steps (seed 2)
# or hopped only after 400k (seed 1); the denoising fit has no peaks for the term's spread to find, and the term
# pays for leaving the standing pose
VARIANTS["fit-16k-updates+dsm-0.3+log-soft-floor+ceiling+off-support-relative+occupancy-entropy"] = [
    *VARIANTS["fit-16k-updates+dsm-0.3+log-soft-floor+ceiling+off-support-relative"], "reward.occupancy_entropy=1.0"]
# MADE's twin of that row: MADE at its default fit (its maximum-likelihood log q has no peaks to find, as the
# denoising fit's has none) with the capped soft floor and the entropy term; with the robust shape the term's MADE
# row stood to 280k, and with the capped soft floor alone MADE stood from 60k to 220k, while the EBM row with both
# left standing in seeds 0 and 1 (seed 0 moving forward from 80k, seed 1 at 1979 over a whole episode at 180k)
VARIANTS["log-soft-floor+ceiling+off-support-relative+occupancy-entropy"] = [
    *VARIANTS["log-soft-floor+ceiling+off-support-relative"], "reward.occupancy_entropy=1.0"]
# MADE's twin row without each demonstration's first 50 steps (demonstrations.skip_first_steps=50): every MADE row
# stood in the expert's start pose, which MADE rates at the expert's lower quartile: z -1.05 for the twin's late
# training states, -0.90 for the forward-moving ones of EBM seed 1 of the denoising entropy row (1.3 nats apart; that
# run's EBM: 7.4), and fitted without the 50 steps leaving the reset state -4.61 and -1.22 (31.9 nats apart;
# benchmarks/results/standing_trap.md); so fitted, MADE puts the standing controller at -9.9 IQRs, below every noisy
# hopper (-2.1 to -5.8), and every shape but robust/floor ranks all five above both standing controllers
# (benchmarks/results/reward_policy_ranking/Hopper-v5_made_skip50_entropy.md)
VARIANTS["skip-50+log-soft-floor+ceiling+off-support-relative+occupancy-entropy"] = [
    *VARIANTS["log-soft-floor+ceiling+off-support-relative+occupancy-entropy"], "demonstrations.skip_first_steps=50"]
# the EBM entropy row with the same skip: its denoising fit already rates standing 7.4 nats below moving
# (standing_trap.md), and the skip moved all three MADE seeds off the standing pose (0.67-0.72 at 300k)
VARIANTS["skip-50+fit-16k-updates+dsm-0.3+log-soft-floor+ceiling+off-support-relative+occupancy-entropy"] = [
    *VARIANTS["fit-16k-updates+dsm-0.3+log-soft-floor+ceiling+off-support-relative+occupancy-entropy"],
    "demonstrations.skip_first_steps=50"]
# the MADE skip row without the entropy term (the paper's reward, shaped): the term's ablation on the plain row that
# hops. Under each skip run's own reward the expert's fresh episodes outscore the run's best policy at every entropy
# weight rescored (0-1; benchmarks/results/ndi_hopper/imitation_return_gap.md); for MADE the expert's lead without
# the term is larger on two seeds of three (668 and 1291 a 1000-step episode against 206 and 697 at weight 1) and
# the same on the third, and without it standing still still earns a density reward of -6.2 to -7.1 a step, where
# the runs' policies earn -0.9 to -1.7
VARIANTS["skip-50+log-soft-floor+ceiling+off-support-relative"] = [
    *VARIANTS["log-soft-floor+ceiling+off-support-relative"], "demonstrations.skip_first_steps=50"]
# Table 7's too-large MI weight on plain NDI, now that a plain row hops (the MADE skip row with the entropy term: 0.67-0.72 at
# 300k at the paper's 0.005): lambda_f = 0.1 with the rows' fixed kernel critic (ROW_CRITIC), whose r_f moves the
# reward by about 0.07 a step at that weight, and with the tight adaptive critic, 0.52 a step
# (benchmarks/results/mi_scale.md)
_SKIP_MADE = "skip-50+log-soft-floor+ceiling+off-support-relative+occupancy-entropy"
VARIANTS[_SKIP_MADE + "+lambda-f-0.1"] = [*VARIANTS[_SKIP_MADE], "reward.lambda_f=0.1"]
VARIANTS[_SKIP_MADE + "+adaptive-critic+lambda-f-0.1"] = [*VARIANTS[_SKIP_MADE], "reward.critic=adaptive",
                                                          "reward.lambda_f=0.1"]
# the adaptive critic at the paper's 0.005: whether it can be the default (where 0.1 then hurts as in Table 7)
# without costing task return at the weight the paper uses
VARIANTS[_SKIP_MADE + "+adaptive-critic"] = [*VARIANTS[_SKIP_MADE], "reward.critic=adaptive"]
# Table 8's acceleration on the two skip rows: the actor pre-trained by BC on the demonstration (100 epochs, the
# paper's for NDI) before phase 2, which it then collects from its first step; an acceleration, so its own row
_SKIP_EBM = "skip-50+fit-16k-updates+dsm-0.3+log-soft-floor+ceiling+off-support-relative+occupancy-entropy"
#: Table 8's acceleration: the suffix of a row whose actor was pre-trained by BC before phase 2.
BC_PRETRAIN = "+bc-pretrain"
for _name in (_SKIP_MADE, _SKIP_EBM):
    VARIANTS[_name + BC_PRETRAIN] = [*VARIANTS[_name], *VARIANTS["bc-pretrain"]]
# lock-step twins of rows (issue 20): the same overrides, the row's seeds trained in one process by
# examples/ndi_sac_lockstep.py; each seed's folder is laid out as its single run's, so the report reads
# it the same way, and the pair of rows is the lock-step equivalence check on Hopper
LOCKSTEP = "+lockstep"
for _name in ("off-support-relative", "expert-replay+off-support-relative"):
    VARIANTS[_name + LOCKSTEP] = VARIANTS[_name]
#: Hopper's protocol: 1000-step episodes, evaluation and checkpoint every 10k steps (threads: 1 by default).
PROTOCOL = ["env.max_episode_steps=1000", "eval.interval=10000", "checkpoint.interval=10000", "progress=false"]
#: The MI critic of every row whose overrides name none: the fixed kernel, the example's default when these rows
#: began (the adaptive critic is the default since 2026-12-24), so each row's command still runs, and resumes, its runs.
ROW_CRITIC = "reward.critic=fixed"
#: The paper's Table 9 for NDI on Hopper (appendix, Table 9: mean +- std of the env steps to expert
#: level with 25 demonstrations; the rows are NDI+MADE then NDI+EBM).
PAPER_TABLE9 = {"made": "0.8M +- 0.2M", "ebm": "0.5M +- 0.1M"}
PAPER_TABLE9_NOTE = "env steps to expert level with 25 demonstrations (appendix, Table 9)"
CURVES = ("eval/return.csv", "eval/return_std.csv", "eval/imitation_return.csv", "eval/episode_length.csv", "train/loss_actor.csv", "train/alpha.csv", "train/fps.csv",
          "train/mi_estimate.csv", "eval/share_above_expert_max.csv", "eval/log_q_z_tail.csv", "eval/log_q_z_median.csv",
          "train/episode_length.csv", "train/episode_return.csv", "train/episodes.csv")


def command(variant: str, seeds: list[int], out: Path, env: str, model: str, frames: int, threads: int = 1) -> list[str]:
    """A row's run: ``examples/ndi_sac.py`` for one seed, or, for a ``+lockstep`` row, all its
    ``seeds`` in one ``examples/ndi_sac_lockstep.py`` process."""
    if variant.endswith(LOCKSTEP):
        script, seed_args = "examples/ndi_sac_lockstep.py", [f"lockstep.seeds=[{','.join(str(s) for s in seeds)}]"]
    elif len(seeds) == 1:
        script, seed_args = "examples/ndi_sac.py", [f"seed={seeds[0]}"]
    else:
        raise SystemExit(f"--variant {variant} runs one seed per command (got {seeds}); its {variant + LOCKSTEP} "
                         "twin, where there is one, runs several in one process.")
    row = VARIANTS[variant]
    critic = [] if any(o.startswith("reward.critic=") for o in row) else [ROW_CRITIC]
    return (["python", script, f"env.name={env}", f"density.model={model}", f"sac.total_frames={frames}", *seed_args,
             f"logger.log_dir={out}", f"logger.exp_name={variant}", f"threads={threads}"]
            + PROTOCOL + critic + row)


def _runs(out: Path, env: str):
    """``{(variant, model): {seed: run_dir}}`` of every run folder found."""
    found: dict[tuple[str, str], dict[int, Path]] = {}
    for variant in VARIANTS:
        for run in sorted((out / variant / env).glob("*_seed*")):
            model, seed = run.name.rsplit("_seed", 1)
            if seed.isdigit() and (run / "logs" / "scalars" / CURVES[0]).exists():  # not a lock-step group's folder
                found.setdefault((variant, model), {})[int(seed)] = run
    return found


def _committed_curves(curves_dir: Path) -> dict[tuple[str, str, int], Path]:
    """``{(variant, model, seed): folder}`` of the curves copied into the results folder so far."""
    found = {}
    for d in sorted(curves_dir.glob("*_seed*")):
        head, seed = d.name.rsplit("_seed", 1)
        variant, model = head.rsplit("_", 1)
        if variant in VARIANTS and (d / CURVES[0]).exists():
            found[(variant, model, int(seed))] = d
    return found


def _steps_to(curve: dict[int, float], norm, level: float = 0.9) -> int | None:
    """The first evaluation at which ``curve`` reaches ``level`` normalised score, or ``None``."""
    steps = sorted(curve)
    return steps_to_threshold(steps, [norm(curve[k]) for k in steps], level)


def _to90_held_text(curve: dict[int, float], norm, level: float = 0.9) -> str:
    """The first crossing of ``level`` and how many evaluations from there on stayed at or above it."""
    steps = sorted(curve)
    held, after = evaluations_held(steps, [norm(curve[k]) for k in steps], level)
    # the evaluations counted are the first crossing and every one after it: the last ``after``
    return "not yet" if after == 0 else f"{steps[-after]} (held {held} of {after})"


def _fraction_text(score: float) -> str:
    """A normalised score to three places, rounded down, so that a score below 0.9 never reads as 0.90."""
    return f"{math.floor(score * 1000) / 1000:.3f}"


def _to90_text(to90: list[int | None]) -> str:
    return ", ".join("not yet" if t is None else str(t) for t in to90)


class CurveComparison(NamedTuple):
    """Two rows' curves on the evaluations every run of both reached (:func:`_compare_curves`)."""

    steps: list[int]
    first_means: list[float]
    second_means: list[float]
    welch_p: float | None
    paired_p: float | None
    first_to90: list[int | None]
    second_to90: list[int | None]


def _compare_curves(first: dict[int, dict[int, float]], second: dict[int, dict[int, float]], norm,
                    min_seeds: int = 2) -> CurveComparison | None:
    """Two rows' curves (``{seed: {step: return}}``) on the evaluations every run of both reached.

    Returns ``None`` when either has fewer than ``min_seeds`` seeds or they share no evaluation, else
    each seed's curve mean over those steps, the two-sided Welch t-test of the means (``None`` unless
    both have 2+ seeds), the two-sided paired t-test, seed against seed (``None`` unless both ran the
    same 2+ seeds), and each seed's steps to 0.9 within them.
    """
    from scipy import stats

    if len(first) < min_seeds or len(second) < min_seeds:
        return None
    steps = sorted(set.intersection(*(set(c) for c in [*first.values(), *second.values()])))
    if not steps:
        return None
    means = [[sum(c[k] for k in steps) / len(steps) for _, c in sorted(row.items())] for row in (first, second)]
    to90 = [[_steps_to({k: c[k] for k in steps}, norm) for _, c in sorted(row.items())] for row in (first, second)]
    welch = (stats.ttest_ind(means[0], means[1], equal_var=False).pvalue
             if len(first) > 1 and len(second) > 1 else None)
    paired = stats.ttest_rel(means[0], means[1]).pvalue if sorted(first) == sorted(second) and len(first) > 1 else None
    return CurveComparison(steps, means[0], means[1], welch, paired, to90[0], to90[1])


def _suffix_twin(curves: dict, variant: str, model: str, suffix: str) -> dict | None:
    """The curves of ``variant``'s twin, the same row without ``suffix``, for ``model``; ``None`` where
    ``variant`` does not end in ``suffix`` or its twin has no runs."""
    return curves.get((variant.removesuffix(suffix), model)) if variant.endswith(suffix) else None


def _lockstep_twins(curves: dict, norm) -> list[str]:
    """The lock-step equivalence check on this task: each ``+lockstep`` row against its single-run twin.

    Per shared seed, the mean of its curve over the evaluations every run of both rows reached, and
    the steps to 0.9; two-sided Welch and paired t-tests of the curve means.
    """
    lines = []
    for (variant, model), lockstep in sorted(curves.items()):
        twin = _suffix_twin(curves, variant, model, LOCKSTEP)
        seeds = sorted(set(lockstep) & set(twin)) if twin else []
        c = _compare_curves({s: twin[s] for s in seeds}, {s: lockstep[s] for s in seeds}, norm)
        if c is None:
            continue
        lines += ["", f"Lock-step twin ({variant}, {model} against {variant.removesuffix(LOCKSTEP)}): seeds "
                  f"{', '.join(map(str, seeds))}, the {len(c.steps)} evaluations {c.steps[0]}-{c.steps[-1]} that every "
                  f"run reached; curve means single {', '.join(f'{m:.0f}' for m in c.first_means)}, lock-step "
                  f"{', '.join(f'{m:.0f}' for m in c.second_means)} (Welch p = {c.welch_p:.2f}, paired p = "
                  f"{c.paired_p:.2f}); steps to 0.9 single {_to90_text(c.first_to90)}, lock-step "
                  f"{_to90_text(c.second_to90)}."]
    return lines


#: Table 7's too-large MI weight: the suffix of a row run at lambda_f = 0.1 instead of the paper's 0.005.
LAMBDA_F_01 = "+lambda-f-0.1"
#: The suffix of a row run with the adaptive kernel critic instead of the rows' fixed one (ROW_CRITIC).
ADAPTIVE_CRITIC = "+adaptive-critic"


def _lambda_f_twin(variant: str, rows) -> list[tuple[str, str]]:
    """The rows to set ``variant`` beside in the Table 7 section, each with what differs between them.

    A lambda-f-0.1 row is set beside its twin at 0.005 with the same critic, and an adaptive-critic
    one also beside the fixed kernel's twin at 0.005 (at 0.005 the adaptive critic moves the
    reward by about 0.026 a step, benchmarks/results/mi_scale.md, so that twin differs in more than
    the weight, and the line says so); an adaptive-critic row at 0.005 is set beside the fixed one.
    """
    if variant.endswith(LAMBDA_F_01):
        same = variant.removesuffix(LAMBDA_F_01)
        candidates = [(same, "weight")]
        if same.endswith(ADAPTIVE_CRITIC):
            candidates.append((same.removesuffix(ADAPTIVE_CRITIC), "weight and critic (the twin's is the fixed kernel)"))
    elif variant.endswith(ADAPTIVE_CRITIC):
        candidates = [(variant.removesuffix(ADAPTIVE_CRITIC), "critic (the twin's is the fixed kernel), both at 0.005")]
    else:
        return []
    return [(twin, differs) for twin, differs in candidates if twin in rows]


def _lambda_f_twins(curves: dict, norm) -> list[str]:
    """Table 7 on this task: each lambda-f-0.1 row against its twins at 0.005, and each adaptive-critic row
    at 0.005 against the fixed kernel's, per seed, on the evaluations that every run of both reached
    (curve means; Welch's two-sided test where both rows have 2+ seeds, and the paired one where both ran
    the same 2+ seeds)."""
    lines = []
    for (variant, model), row in sorted(curves.items()):
        for twin_name, differs in _lambda_f_twin(variant, {v for v, m in curves if m == model}):
            c = _compare_curves(row, curves[(twin_name, model)], norm, min_seeds=1)
            if c is None:
                continue
            tests_text = ("" if c.welch_p is None else f"; Welch p = {c.welch_p:.2f}") + (
                "" if c.paired_p is None else f", paired p = {c.paired_p:.2f}")
            lines.append(f"| {variant}, {model} | {twin_name} | {differs} | {len(c.steps)} ({c.steps[0]}-{c.steps[-1]}) | "
                         + ", ".join(f"s{s} {m:.0f}" for s, m in zip(sorted(row), c.first_means)) + " | "
                         + ", ".join(f"s{s} {m:.0f}" for s, m in zip(sorted(curves[(twin_name, model)]), c.second_means))
                         + f"{tests_text} | {_to90_text(c.first_to90)} | {_to90_text(c.second_to90)} |")
    if not lines:
        return []
    return ["", "## Table 7: lambda_f = 0.1 against the paper's 0.005, and the critic", "",
            "Each lambda-f-0.1 row beside its twins at 0.005, and each adaptive-critic row at 0.005 beside the fixed "
            "kernel's: each seed's mean return over the evaluations that every run of both rows reached, and steps "
            "to 0.9 within them. The paper's Table 7 (NDI+EBM, 25 demonstrations, Hopper): 3502 +- 315 at 0.005, "
            "1011 +- 124 at 0.1.", "",
            "| row | twin | differs in | evaluations | curve means of the row | of the twin | steps to 0.9, row "
            "| twin |", "|---|---|---|---|---|---|---|---|", *lines]


#: The earlier level at which a BC-pretraining row is set beside its twin (BC alone scores about 0.34 on Hopper).
EARLY_LEVEL = 0.75


def _bc_pretrain_twins(curves: dict, norm) -> list[str]:
    """Table 8 on this task: each ``+bc-pretrain`` row beside its plain twin (the same row without pre-training).

    Per seed that both rows ran, on the evaluations both runs of that seed reached: the curve means and the
    steps to ``EARLY_LEVEL`` and to 0.9; under the table, for each row with two or more such seeds, the mean gap
    of its curve means to the twin's and a paired two-sided t-test of them, seed against seed. The pre-trained
    row is an acceleration, so these lines are the only place it meets plain NDI's numbers.
    """
    from scipy import stats

    lines, paired = [], []
    for (variant, model), row in sorted(curves.items()):
        twin = _suffix_twin(curves, variant, model, BC_PRETRAIN)
        pairs = []
        for seed in sorted(set(row) & set(twin or {})):
            c = _compare_curves({seed: row[seed]}, {seed: twin[seed]}, norm, min_seeds=1)
            if c is None:
                continue
            row_mean, twin_mean = c.first_means[0], c.second_means[0]
            pairs.append((row_mean, twin_mean))
            early = [_steps_to({k: r[seed][k] for k in c.steps}, norm, EARLY_LEVEL) for r in (row, twin)]
            lines.append(f"| {variant.removesuffix(BC_PRETRAIN)}, {model} | {seed} | {len(c.steps)} "
                         f"({c.steps[0]}-{c.steps[-1]}) | {row_mean:.0f} | {twin_mean:.0f} | {_to90_text(early)} | "
                         f"{_to90_text(c.first_to90 + c.second_to90)} |")
        if len(pairs) > 1:
            gaps = [r - t for r, t in pairs]
            p = stats.ttest_rel(*zip(*pairs)).pvalue
            paired.append(f"{variant.removesuffix(BC_PRETRAIN)}, {model}: over {len(pairs)} seeds the pre-trained "
                          f"curve mean is {sum(gaps) / len(gaps):+.0f} on average (paired t-test of the seeds' "
                          f"curve means, two-sided: p = {p:.2f}).")
    if not lines:
        return []
    return ["", "## Table 8: BC pretraining against the same row without it", "",
            "Each +bc-pretrain row (the actor pre-trained by BC on the demonstration, 100 epochs) beside its twin, "
            "seed by seed, on the evaluations that both runs of the seed reached: curve means, and steps to "
            f"{EARLY_LEVEL} and to 0.9 normalised score within them (pre-trained, then twin).", "",
            f"| twin row | seed | evaluations | curve mean, pre-trained | curve mean, twin | steps to {EARLY_LEVEL} "
            "| steps to 0.9 |", "|---|---|---|---|---|---|---|", *lines, *(["", *paired] if paired else [])]


def oracle_curves(env: str) -> dict[int, dict[int, float]]:
    """``{seed: {step: return}}`` of the oracle, the library's SAC on the env's own reward with the same learner
    settings (``benchmarks/learner_vs_sb3.py``'s ``ours`` runs, committed); empty where there are none."""
    found = {}
    for d in sorted((ORACLE_CURVES / env / "ours").glob("seed*")):
        if (d / "eval" / "return.csv").exists() and d.name[4:].isdigit():
            found[int(d.name[4:])] = read_curve(d / "eval", "return.csv")
    return found


def _against_oracle(curves: dict, oracle: dict[int, dict[int, float]], norm) -> list[str]:
    """Each plain row (no acceleration) with 2+ seeds against SAC on the env's own reward (the issue's oracle)."""
    if len(oracle) < 2:
        return []
    lines = ["", "## Plain NDI against the oracle", "",
             f"The oracle: the library's SAC on the env's own reward, the same learner settings and seeds "
             f"({', '.join(map(str, sorted(oracle)))}), 1 thread (`benchmarks/results/learner_vs_sb3/`, its `ours` "
             "runs). Curve means: each seed's mean return over the evaluations that every run of both rows reached, "
             "two-sided Welch t-test; steps to 0.9 within those evaluations.", "",
             "| row | evaluations | row's curve means | oracle's | Welch p | row's steps to 0.9 | oracle's |",
             "|---|---|---|---|---|---|---|"]
    for (variant, model), seeds in sorted(curves.items()):
        if any(variant.startswith(a) or f"+{a}" in variant for a in ACCELERATIONS):
            continue
        c = _compare_curves(seeds, oracle, norm)
        if c is None:
            continue
        lines.append(f"| {variant}, {model} | {len(c.steps)} ({c.steps[0]}-{c.steps[-1]}) | "
                     f"{', '.join(f'{m:.0f}' for m in c.first_means)} | {', '.join(f'{m:.0f}' for m in c.second_means)} | "
                     f"{c.welch_p:.2f} | {_to90_text(c.first_to90)} | {_to90_text(c.second_to90)} |")
    return lines


def _copy_final_evaluation(run: Path, dest: Path) -> None:
    """``dest/final_evaluation.json``: the scalars of a finished run's ``final_policy.pt`` (its final
    return and, with a shipped expert, the normalised imitation KL of the paper's Tables 6-7), so they
    outlive the run folder; nothing for a run that has not finished. Its ``frames`` says which end it
    evaluated: a run resumed to a larger budget rewrites the file when it reaches the new end."""
    final = run / "final_policy.pt"
    if final.is_file():
        atomic_write_text(json.dumps(read_final_result(final), indent=2, sort_keys=True) + "\n",
                          dest / FINAL_EVALUATION)


def report(args: argparse.Namespace) -> None:
    out, results = Path(args.out), Path(args.results)
    ref = reference_returns(args.env)
    runs = _runs(out, args.env)
    for (variant, model), seeds in runs.items():
        for seed, run in seeds.items():
            dest = results / "curves" / f"{variant}_{model}_seed{seed}"
            copy_run_curves(run, dest, CURVES, extra_files=(".hydra/overrides.yaml", "reward_diagnostic.md"))
            _copy_final_evaluation(run, dest)
    # the table reads the committed copies, so runs of earlier sessions (whose folders are gone)
    # stay in it beside the ones just copied
    curves: dict[tuple[str, str], dict[int, dict[int, float]]] = {}
    q_peak: dict[tuple[str, str], dict[int, float]] = {}
    for (variant, model, seed), curve_dir in _committed_curves(results / "curves").items():
        steps, values = read_scalar_csv(curve_dir / CURVES[0])
        curves.setdefault((variant, model), {})[seed] = dict(zip(steps, values))
        # SAC's actor loss is alpha log pi - Q(s, pi(s)): minus it is the critic's value estimate
        _, actor_loss = read_scalar_csv(curve_dir / "train/loss_actor.csv")
        q_peak.setdefault((variant, model), {})[seed] = -min(actor_loss) if actor_loss else float("nan")
    if not curves:
        raise SystemExit(f"no run folders under {out}/<variant>/{args.env}/ and no curves in {results}/curves/")

    def norm(r: float) -> float:
        return (r - ref.random_mean) / (ref.expert_mean - ref.random_mean)

    hopper = args.env.startswith("Hopper")
    act_dim = int(gym.make(args.env).action_space.shape[0])
    entropy_cap = act_dim * math.log(2)  # the entropy of the uniform policy on [-1, 1]^act_dim

    _, _, lines = report_header(f"NDI on {args.env} from one demonstration: plain and accelerated (issue 15)",
                                "ndi_hopper.py", threads=1)
    lines += ["", f"Normalised score = (R - {ref.random_mean:.0f}) / ({ref.expert_mean:.0f} - {ref.random_mean:.0f}), "
              "the shipped expert's and the uniform policy's returns. Each run: `examples/ndi_sac.py` with the "
              f"overrides of its row (`{' '.join(PROTOCOL)}`, plus those in `curves/<run>/overrides.yaml`; a row that names "
              f"no critic ran with the fixed kernel, the default then, which its command now pins: `{ROW_CRITIC}`); "
              "a `+lockstep` row's seeds ran together in one `examples/ndi_sac_lockstep.py` process (issue 20), "
              "its twin's overrides, 1 thread. "
              "Runs ran two at a time, 1 thread each (at times beside the test suite or a third run); returns do not "
              "depend on the load."
              + (" From 2026-12-18 a run that reached 0.9 was stopped 30k env steps later, to free its core for the "
                 "next seed (on 2026-12-19 two were stopped 10k later, at the end of the session: "
                 "expert-replay+off-support-relative ebm seed 2 and made seed 1). A return near 1000 with a small "
                 "spread is the hopper standing still (its healthy bonus alone)." if hopper else ""), "",
              "Peak Q: the run's largest value estimate Q(s, pi(s)), read as minus SAC's actor loss "
              "(alpha log pi - Q). Every NDI reward is <= 0 (plus at most 0.005 of MI term) and the entropy "
              f"bonus -alpha log pi averages at most alpha log {2 ** act_dim} on {args.env}'s [-1, 1]^{act_dim} "
              f"actions, so a true soft value is at most about (0.005 + {entropy_cap:.2f} alpha) / (1 - gamma), "
              f"{entropy_cap / 0.01:.0f} alpha at gamma 0.99 "
              "(each run's temperature: curves/<run>/train/alpha.csv). Rows in relative absorbing form "
              "(off-support-relative) measure every reward from the absorbing reward r_abs, which shifts "
              "every value, and the bound, by -r_abs / (1 - gamma)"
              + (": about 190 for MADE on Hopper-v5 (r_abs about -1.9," if hopper else " (r_abs:")
              + " run folder's reward_diagnostic.md). The lambda-f-0.1 row weighs the MI "
              "term 20 times more (lambda_f 0.1 instead of 0.005), which scales the bound's MI part alike. The "
              "log-standardized and log-soft-floor rows reward log q in spreads from the expert's median, so above "
              "the median a reward is positive (the expert's own pairs: 95 % quantile +0.62 in the fit-16k rows' "
              "reward_diagnostic.md); the "
              "occupancy-entropy rows add a term that is positive where the policy's states are more spread "
              "than the expert's.", "",
              "| row | seeds | last step | last return per seed | best return per seed (normalised, rounded down) | steps to 0.9 per seed "
              "(evaluations from there on at or above 0.9) | peak Q per seed |",
              "|---|---|---|---|---|---|---|"]
    for (variant, model), seeds in sorted(curves.items()):
        last = {s: max(c) for s, c in seeds.items()}
        best = {s: max(c.values()) for s, c in seeds.items()}
        lines.append(f"| {variant}, {model} | {len(seeds)} | {', '.join(str(last[s]) for s in sorted(seeds))} | "
                     + ", ".join(f"{seeds[s][last[s]]:.0f}" for s in sorted(seeds)) + " | "
                     + ", ".join(f"{best[s]:.0f} ({_fraction_text(norm(best[s]))})" for s in sorted(seeds))
                     + " | " + ", ".join(_to90_held_text(seeds[s], norm) for s in sorted(seeds))
                     + " | " + ", ".join(f"{q_peak[(variant, model)][s]:.0f}" for s in sorted(seeds)) + " |")
    lines += _lockstep_twins(curves, norm)
    lines += _lambda_f_twins(curves, norm)
    lines += _bc_pretrain_twins(curves, norm)
    lines += _against_oracle(curves, oracle_curves(args.env), norm)
    if hopper:
        lines += ["", "The paper's Table 9 for NDI on Hopper, " + PAPER_TABLE9_NOTE + ": "
                  + ", ".join(f"NDI+{m.upper()} {v}" for m, v in PAPER_TABLE9.items())
                  + ". Ours: one demonstration, to 0.9 of the expert's return."]
    lines += ["", "## Curves (return at each evaluation)", ""]
    steps = sorted({k for seeds in curves.values() for c in seeds.values() for k in c})
    names = [(v, m, s) for (v, m), seeds in sorted(curves.items()) for s in sorted(seeds)]
    lines += ["| env steps | " + " | ".join(f"{v} {m} s{s}" for v, m, s in names) + " |",
              "|---|" + "---|" * len(names)]
    for k in steps:
        cells = [curves[(v, m)][s].get(k) for v, m, s in names]
        lines.append(f"| {k} | " + " | ".join("" if c is None else f"{c:.0f}" for c in cells) + " |")
    results.mkdir(parents=True, exist_ok=True)
    atomic_write_text("\n".join(lines) + "\n", results / "README.md")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    rows = sorted(curves.items())  # one panel per row (variant, model), a line per seed
    cols = 3
    n_rows = (len(rows) + cols - 1) // cols
    fig, axes = plt.subplots(n_rows, cols, figsize=(4 * cols, 2.6 * n_rows), sharex=True, sharey=True, squeeze=False)
    for ax, ((variant, model), seeds) in zip(axes.flat, rows):
        for s, c in sorted(seeds.items()):
            ks = sorted(c)
            ax.plot(ks, [c[k] for k in ks], lw=1, label=f"seed {s}")
        ax.axhline(ref.expert_mean, color="k", ls="--", lw=0.8)
        ax.axhline(ref.random_mean + 0.9 * (ref.expert_mean - ref.random_mean), color="g", ls=":", lw=0.8)
        ax.axhline(1000, color="grey", ls=":", lw=0.8)
        ax.set_title(f"{variant}, {model}", fontsize=8)
        ax.legend(fontsize=6, loc="lower right")
    for ax in axes.flat[len(rows):]:
        ax.axis("off")
    for ax in axes[-1]:
        ax.set_xlabel("env steps")
    for ax in axes[:, 0]:
        ax.set_ylabel(f"{args.env} return", fontsize=8)
    fig.suptitle("Deterministic evaluation return (5 episodes); dashed: expert, green: 0.9, grey: standing still",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(results / f"{args.env}.png", dpi=100)


def pack(args) -> None:
    """Light copies of the run folders (no replay buffer) under ``--into``, to commit: the runs go on
    from them next session when the machine's run folders are gone (``unpack``). A lock-step group's
    folder is packed with its seeds' folders as members (``pack_run(members=...)``)."""
    into, out = Path(args.into), Path(args.out)
    grouped = set()  # lock-step seeds' folders, packed with their group's: it holds their one checkpoint
    for variant in VARIANTS:
        for group in sorted((out / variant / args.env).glob("*_lockstep_seeds*")):
            if checkpoint_frames(group) is None:
                continue
            register_lockstep_resolver()  # a lock-step config may name folders with ${join:...}
            members = lockstep_seed_dirs(load_run_config(group, resolve=True), group)
            dest = pack_run(group, into / variant / args.env / group.name, members=[m for m in members if m.is_dir()])
            grouped.update(m.resolve() for m in members)
            print(f"{variant} {group.name}: checkpoint at {checkpoint_frames(dest)} frames, with "
                  f"{', '.join(m.name for m in members)}, {_size_mib(dest):.1f} MiB in {dest}")
    for (variant, model), seeds in sorted(_runs(out, args.env).items()):
        for seed, run in sorted(seeds.items()):
            if run.resolve() in grouped:
                continue
            if checkpoint_frames(run) is None:
                print(f"{variant} {model} seed {seed}: no checkpoint in {run} (nor a group's beside it), not packed")
                continue
            dest = pack_run(run, into / variant / args.env / run.name)
            print(f"{variant} {model} seed {seed}: checkpoint at {checkpoint_frames(dest)} frames, "
                  f"{_size_mib(dest):.1f} MiB in {dest}")


def _size_mib(folder: Path) -> float:
    return sum(f.stat().st_size for f in folder.rglob("*") if f.is_file()) / 2**20


def unpack(args) -> None:
    """The packs under ``--into`` back as run folders under OUT, where a rerun of their command resumes
    them; a run folder already at or beyond its pack is left alone."""
    for target, frames, unpacked in unpack_runs(args.into, args.out, pattern=f"*/{args.env}/*_seed*"):
        print(f"{target}: light checkpoint at {frames} frames" if unpacked
              else f"{target}: left as it is (checkpoint at {frames} frames)")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="what", required=True)
    c = sub.add_parser("command", help="print a run's command")
    c.add_argument("--variant", choices=list(VARIANTS), required=True)
    c.add_argument("--seed", type=int, nargs="+", required=True, help="one seed; a +lockstep row takes several")
    c.add_argument("--threads", type=int, default=1)
    c.add_argument("--model", default="made", choices=["made", "ebm"])
    c.add_argument("--frames", type=int, default=300_000)
    c.add_argument("--env", default="Hopper-v5")
    c.add_argument("--out", type=Path, required=True)
    r = sub.add_parser("report", help="copy the curves and write the table")
    r.add_argument("out")
    r.add_argument("--env", default="Hopper-v5")
    r.add_argument("--results", default=str(ROOT / "benchmarks" / "results" / "ndi_hopper"))
    for name, helptext in (("pack", "light copies of the run folders (no replay buffer), to commit"),
                           ("unpack", "the light copies back as run folders, to resume")):
        k = sub.add_parser(name, help=helptext)
        k.add_argument("out", help="the runs' folder (logger.log_dir)")
        k.add_argument("--into", default=str(LIGHT), help=f"the light copies' folder (default {LIGHT.relative_to(ROOT)})")
        k.add_argument("--env", default="Hopper-v5")
    args = p.parse_args(argv)
    if args.what == "command":
        print(shlex.join(command(args.variant, args.seed, args.out, args.env, args.model, args.frames,
                                  args.threads)))
    else:
        {"report": report, "pack": pack, "unpack": unpack}[args.what](args)


if __name__ == "__main__":
    main()
