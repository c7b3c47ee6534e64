"""A sweep's report: per-run CSV, the paper-style table (markdown and CSV), IQM aggregates, learning curves."""
from __future__ import annotations

import csv
import io
import json
import os
import platform
import statistics
import subprocess
from datetime import datetime, timezone
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import torch

from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.experts.reference import reference_returns
from torchrl_ndi.metrics import evaluations_held, iqm_with_ci, normalized_score, steps_to_threshold
from torchrl_ndi.sweeps.runner import DONE_FILE, FAILED_FILE, SPEC_FILE, read_final_result
from torchrl_ndi.sweeps.spec import METHOD_SCRIPTS, RunSpec

__all__ = ["RunRecord", "collect_runs", "write_report"]

_CURVE = Path("logs") / "scalars" / "eval" / "return.csv"


@dataclass
class RunRecord:
    """One run folder as the report sees it."""

    spec: RunSpec
    status: str                       # "done", "failed" or "pending"
    eval_return: float | None = None
    frames: int = 0
    seconds: float = 0.0
    command: list[str] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)     # the evaluation curve
    returns: list[float] = field(default_factory=list)
    imitation_kl: float | None = None                  # normalised E_pi[KL(pi || pi_E)], if measured

    @property
    def group(self) -> tuple[str, str, str]:
        return self.spec.env, self.spec.method, self.spec.setting_name


def read_scalar_csv(path: Path) -> tuple[list[int], list[float]]:
    """``(steps, values)`` of a TorchRL CSV logger's ``step,value`` file; empty when it is missing."""
    if not path.exists():
        return [], []
    steps, values = [], []
    for row in csv.reader(path.read_text().splitlines()):
        if len(row) >= 2:
            steps.append(int(float(row[0])))
            values.append(float(row[1]))
    return steps, values


def _hydra_run_spec(run_dir: Path) -> RunSpec | None:
    """The :class:`RunSpec` of a run folder that Hydra made (``python examples/ndi_sac.py -m seed=0,1,2``).

    The method is the script's (``.hydra/hydra.yaml``'s job name), the task and seed come from
    its resolved config, and its command-line overrides other than the seed and Hydra's own are
    its settings. ``None`` when the folder is not an example's run.
    """
    import yaml

    try:
        config = yaml.safe_load((run_dir / ".hydra" / "config.yaml").read_text())
        job = yaml.safe_load((run_dir / ".hydra" / "hydra.yaml").read_text())["hydra"]["job"]["name"]
        overrides = yaml.safe_load((run_dir / ".hydra" / "overrides.yaml").read_text()) or []
    except (OSError, KeyError, TypeError, yaml.YAMLError):
        return None
    methods = {Path(script).stem: method for method, script in METHOD_SCRIPTS.items()}
    if job not in methods or not isinstance(config, dict):
        return None
    settings = {}
    for item in overrides:
        key, _, value = str(item).partition("=")
        key = key.lstrip("+~")
        if key and key != "seed" and not key.startswith("hydra"):
            settings[key] = value
    env = config["env"].get("name", "unknown") if isinstance(config.get("env"), dict) else "unknown"
    return RunSpec(method=methods[job], env=env, seed=int(config.get("seed", 0)), settings=settings)


def collect_runs(sweep_dir: str | os.PathLike) -> list[RunRecord]:
    """Every run folder under ``sweep_dir``, finished or not.

    A sweep's run folders (with a ``run.json``) and the run folders of a Hydra multirun of an
    example (``python examples/ndi_sac.py -m seed=0,1,2``, with ``.hydra/``; finished when their
    ``final_policy.pt`` exists) both count.
    """
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise FileNotFoundError(f"No sweep folder at {sweep_dir}.")
    records = []
    for hydra_dir in sorted(sweep_dir.rglob(".hydra")):
        run_dir = hydra_dir.parent
        if (run_dir / SPEC_FILE).exists():
            continue  # a sweep's own run, read below
        spec = _hydra_run_spec(run_dir)
        if spec is None:
            continue
        steps, returns = read_scalar_csv(run_dir / _CURVE)
        final = run_dir / "final_policy.pt"
        if final.exists():
            done = read_final_result(final)
            command = ["python", f"examples/{METHOD_SCRIPTS[spec.method]}", f"seed={spec.seed}",
                       *(f"{k}={v}" for k, v in spec.settings.items())]
            records.append(RunRecord(spec, "done", done["eval_return"], done["frames"], 0.0, command, steps, returns,
                                     done.get("imitation_kl_normalized")))
        else:
            records.append(RunRecord(spec, "pending", steps=steps, returns=returns))
    for spec_file in sorted(sweep_dir.rglob(SPEC_FILE)):
        run_dir = spec_file.parent
        spec = RunSpec(**json.loads(spec_file.read_text()))
        steps, returns = read_scalar_csv(run_dir / _CURVE)
        if (run_dir / DONE_FILE).exists():
            done = json.loads((run_dir / DONE_FILE).read_text())
            records.append(RunRecord(spec, "done", done["eval_return"], done["frames"], done["seconds"],
                                     done.get("command", []), steps, returns, done.get("imitation_kl_normalized")))
        else:
            status = "failed" if (run_dir / FAILED_FILE).exists() else "pending"
            records.append(RunRecord(spec, status, steps=steps, returns=returns))
    if not records:
        raise ValueError(f"{sweep_dir} holds no run folders (no {SPEC_FILE}, no Hydra run with .hydra/); run the "
                         "sweep first.")
    return records


def _fmt(values: list[float], digits: int = 1) -> str:
    if not values:
        return "n/a"
    t = torch.tensor(values, dtype=torch.float64)
    std = t.std(unbiased=False).item() if len(values) > 1 else 0.0
    return f"{t.mean().item():.{digits}f} ± {std:.{digits}f}"


def _markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _csv(header: list[str], rows: list[list]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(header)
    writer.writerows(rows)
    return buf.getvalue()


def write_report(sweep_dir: str | os.PathLike, *, out_dir: str | os.PathLike | None = None,
                 threshold_fraction: float = 1.0, title: str | None = None, plots: bool = True) -> Path:
    """Writes the report of a sweep and returns the markdown file.

    * ``runs.csv``: one row per run (status, final return, normalised score, frames, seconds),
      and ``commands.txt``: the exact command of every finished run.
    * ``table.md`` / ``table.csv``: per task, method and setting, the final deterministic
      evaluation return and the normalised score ``(R - R_random) / (R_expert - R_random)``
      (mean ± std over seeds, references from
      :func:`~torchrl_ndi.experts.reference_returns`), and the env steps until the evaluation
      return first reached ``threshold_fraction`` of the expert's (Table 9; the mean over the
      seeds that reached it, with how many did), and the median wall time of a run (for
      budgeting a sweep; it depends on how many runs shared the machine, ``--parallel``).
    * ``seeds.md`` / ``seeds.csv``: per finished run (task, method, setting, seed), the env steps
      to ``threshold_fraction`` of the expert's return, how many of the evaluations from that one on
      stayed at or above it (:func:`~torchrl_ndi.metrics.evaluations_held`), the best and the final
      evaluation return: a mean of first crossings hides a seed that touched the level once and fell
      back, or one that never reached it.
    * the IQM of the normalised scores over tasks and seeds per method and setting, with a 95 %
      stratified-bootstrap CI (rliable's method) when there are at least 2 scores.
    * ``curves_<env>.png``: return against env steps, the mean over seeds and a band from
      the lowest to the highest seed, one line per method and setting (matplotlib).

    Runs that failed or are not finished are listed, never counted.
    """
    sweep_dir = Path(sweep_dir)
    out_dir = Path(out_dir or sweep_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    records = collect_runs(sweep_dir)
    refs = {}
    for env in sorted({r.spec.env for r in records}):
        try:
            refs[env] = reference_returns(env)
        except ValueError:
            refs[env] = None

    def score(env: str, value: float) -> float | None:
        ref = refs[env]
        if ref is None:
            return None
        return normalized_score(torch.tensor([value]), random_return=ref.random_mean,
                                expert_return=ref.expert_mean).item()

    run_rows = [[r.spec.run_id, r.status, "" if r.eval_return is None else f"{r.eval_return:.3f}",
                 "" if r.eval_return is None or refs[r.spec.env] is None else f"{score(r.spec.env, r.eval_return):.4f}",
                 r.frames, f"{r.seconds:.0f}"] for r in records]
    atomic_write_text(_csv(["run", "status", "eval_return", "normalized_score", "frames", "seconds"], run_rows),
                      out_dir / "runs.csv")
    atomic_write_text("".join(" ".join(r.command) + "\n" for r in records if r.command), out_dir / "commands.txt")

    groups: dict[tuple[str, str, str], list[RunRecord]] = defaultdict(list)
    for r in records:
        if r.status == "done":
            groups[r.group].append(r)
    # the return whose normalised score is threshold_fraction, per task with references
    levels = {env: ref.random_mean + threshold_fraction * (ref.expert_mean - ref.random_mean)
              for env, ref in refs.items() if ref is not None}
    header = ["task", "method", "setting", "seeds", "return", "normalized score",
              f"steps to score {threshold_fraction:g}", "imitation KL (normalised)", "minutes per run (median)"]
    rows, csv_rows = [], []
    by_method: dict[tuple[str, str], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for (env, method, setting), runs in sorted(groups.items()):
        returns = [r.eval_return for r in runs]
        scores = [score(env, v) for v in returns] if refs[env] is not None else []
        for s in scores:
            by_method[(method, setting)][env].append(s)
        reached = [steps_to_threshold(r.steps, r.returns, levels[env]) for r in runs if r.steps] if env in levels else []
        hit = [s for s in reached if s is not None]
        if not reached:
            steps_cell = "n/a"
        elif not hit:
            steps_cell = f"not reached (0 of {len(reached)})"
        else:
            steps_cell = f"{sum(hit) / len(hit):.0f} ({len(hit)} of {len(reached)})"
        kls = [r.imitation_kl for r in runs if r.imitation_kl is not None]
        minutes = statistics.median(r.seconds for r in runs) / 60
        rows.append([env, method, setting, str(len(runs)), _fmt(returns), _fmt(scores, 3), steps_cell,
                     _fmt(kls, 3), f"{minutes:.1f}"])
        t = torch.tensor(returns, dtype=torch.float64)
        csv_rows.append([env, method, setting, len(runs), t.mean().item(), t.std(unbiased=False).item(),
                         "" if not scores else sum(scores) / len(scores), steps_cell,
                         "" if not kls else sum(kls) / len(kls), minutes])
    atomic_write_text(_csv(["task", "method", "setting", "seeds", "return_mean", "return_std",
                            "normalized_score_mean", "steps_to_threshold", "imitation_kl_normalized_mean",
                            "minutes_per_run_median"],
                           csv_rows), out_dir / "table.csv")

    seed_header = ["task", "method", "setting", "seed", f"steps to score {threshold_fraction:g}", "held",
                   "best return", "final return"]
    seed_rows = []
    for (env, method, setting), runs in sorted(groups.items()):
        for r in sorted(runs, key=lambda run: run.spec.seed):
            if env not in levels or not r.steps:
                first, held = "n/a", "n/a"
            else:
                kept, after = evaluations_held(r.steps, r.returns, levels[env])
                # the evaluations counted are the first crossing and every one after it: the last ``after``
                first, held = ("not reached", "") if after == 0 else (str(r.steps[-after]), f"{kept} of {after}")
            seed_rows.append([env, method, setting, str(r.spec.seed), first, held,
                              f"{max(r.returns):.1f}" if r.returns else "",
                              "" if r.eval_return is None else f"{r.eval_return:.1f}"])
    atomic_write_text(_csv(seed_header, seed_rows), out_dir / "seeds.csv")
    atomic_write_text("\n".join([f"# {title or sweep_dir.name}: per seed", "",
                                  f"\"held\": evaluations at or above {threshold_fraction:g} of the expert's "
                                  "normalised score from the first one on, of all evaluations from there.", "",
                                  _markdown(seed_header, seed_rows)]), out_dir / "seeds.md")

    iqm_rows = []
    for (method, setting), per_task in sorted(by_method.items()):
        flat = [s for v in per_task.values() for s in v]
        if len(flat) >= 2:
            est = iqm_with_ci(dict(per_task))
            iqm_rows.append([method, setting, str(len(per_task)), str(len(flat)),
                             f"{est.value:.3f} [{est.low:.3f}, {est.high:.3f}]"])
        else:
            iqm_rows.append([method, setting, str(len(per_task)), str(len(flat)),
                             "n/a" if not flat else f"{flat[0]:.3f} (one score)"])

    pending = [r.spec.run_id + f" ({r.status})" for r in records if r.status != "done"]
    lines = [f"# {title or sweep_dir.name}", "", _provenance(sweep_dir), "",
             f"{sum(r.status == 'done' for r in records)} of {len(records)} runs finished. Returns are the final "
             "deterministic evaluation on the true env reward; mean ± std over seeds.", ""]
    lines += ["## Results", "", _markdown(header, rows)]
    lines += ["## Reference returns", "",
              _markdown(["task", "expert", "random", "episodes", "source"],
                        [[env, "n/a", "n/a", "", "none"] if ref is None else
                         [env, f"{ref.expert_mean:.1f} ± {ref.expert_std:.1f}",
                          f"{ref.random_mean:.1f} ± {ref.random_std:.1f}", str(ref.episodes), ref.source]
                         for env, ref in refs.items()])]
    lines += ["## IQM of normalised scores (95 % stratified bootstrap CI)", "",
              _markdown(["method", "setting", "tasks", "scores", "IQM [CI]"], iqm_rows)]
    lines += ["Per seed (steps to the level, evaluations that held it, best and final return): `seeds.md`.", ""]
    if pending:
        lines += ["## Not counted", ""] + [f"- {p}" for p in pending] + [""]
    if plots:
        for env in sorted({g[0] for g in groups}):
            png = _plot_curves(env, {k: v for k, v in groups.items() if k[0] == env}, out_dir)
            if png is not None:
                lines += [f"![{env}]({png.name})", ""]
    report = out_dir / "report.md"
    atomic_write_text("\n".join(lines), report)
    return report


def _provenance(sweep_dir: Path) -> str:
    """Machine, date and commit of the report, and where each run's command is recorded."""
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                cwd=Path(__file__).parent, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return (f"Report of `{sweep_dir}` written {datetime.now(timezone.utc):%Y-%m-%d %H:%M} UTC on "
            f"{platform.system()} {platform.machine()} ({os.cpu_count()} CPUs), Python {platform.python_version()}, "
            f"torchrl-ndi commit {commit or 'unknown'}. Every run's exact command is in `commands.txt` "
            "beside this report (and in its folder's `done.json`).")


def _plot_curves(env: str, groups: dict, out_dir: Path) -> Path | None:
    try:
        import matplotlib
    except ImportError as err:
        raise ImportError("The report's curves need matplotlib: pip install 'torchrl-ndi[sweep]', or pass "
                          "plots=False.") from err

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0 + 0.18 * len(groups)))
    drawn = False
    for (_, method, setting), runs in sorted(groups.items()):
        label = method if setting == "default" else f"{method} ({setting})"
        curves = [(r.steps, r.returns) for r in runs if len(r.steps) > 1 and r.frames > 0]
        if not curves:  # BC has no env steps: its final return as a level
            ax.axhline(sum(r.eval_return for r in runs) / len(runs), ls="--", lw=1, label=label, color="gray")
            drawn = True
            continue
        steps = sorted(set.intersection(*(set(s) for s, _ in curves)))
        if not steps:
            continue
        table = torch.tensor([[dict(zip(s, v))[k] for k in steps] for s, v in curves])
        line, = ax.plot(steps, table.mean(0), label=label)
        ax.fill_between(steps, table.min(0).values, table.max(0).values, alpha=0.2, color=line.get_color())
        drawn = True
    if not drawn:
        plt.close(fig)
        return None
    ax.set_xlabel("env steps")
    ax.set_ylabel("evaluation return")
    ax.set_title(f"{env}: mean over seeds, band = min to max")
    # below the axes: long setting names would cover the curves
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=1, frameon=False)
    fig.tight_layout()
    path = out_dir / f"curves_{env.replace('/', '-')}.png"
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, path)
    return path
