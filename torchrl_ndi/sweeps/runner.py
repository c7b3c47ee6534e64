"""Running a sweep: each run in its own folder, locally in parallel or as Ray tasks; finished runs skipped."""
from __future__ import annotations

import ctypes
import ctypes.util
import json
import logging
import os
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import torch
from tqdm.auto import tqdm

from torchrl_ndi.atomic_io import atomic_write_text
from torchrl_ndi.sweeps.spec import LOCKSTEP_SCRIPTS, RunSpec, SweepSpec, default_examples_dir, lockstep_command

__all__ = ["RunOutcome", "run_sweep", "execute_run", "execute_lockstep_group", "stop_runs", "read_final_result", "DONE_FILE", "FAILED_FILE",
           "SPEC_FILE", "SWEEP_FILE"]

log = logging.getLogger(__name__)

SWEEP_FILE = "sweep.json"   # the sweep's own spec, in the sweep folder
SPEC_FILE = "run.json"      # the run's spec, written before it starts
DONE_FILE = "done.json"     # written when the script succeeded (what the report reads)
FAILED_FILE = "failed.json"  # the last failure's exit code and stderr tail
_LOG_FILE = "output.log"


@dataclass
class RunOutcome:
    """What happened to one run: ``"done"``, ``"skipped"`` (done before) or ``"failed"``."""

    run_id: str
    status: str
    seconds: float = 0.0
    message: str = ""


_LIVE: set[subprocess.Popen] = set()  # the runs this process has started and not yet reaped
_LIVE_LOCK = threading.Lock()
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:  # in the child, between fork and exec (Linux only)
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


def _spawn(cmd: list[str], out) -> subprocess.Popen:
    """Starts a run in its own process group; on Linux it is sent SIGTERM if the runner dies,
    even by ``kill -9`` (``PR_SET_PDEATHSIG``), so no run outlives its sweep."""
    linux = sys.platform.startswith("linux")
    proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=_die_with_parent if linux else None)
    with _LIVE_LOCK:
        _LIVE.add(proc)
    return proc


def _stop(proc: subprocess.Popen, grace_s: float = 10.0) -> None:
    """SIGTERM to the run's process group, SIGKILL after ``grace_s``."""
    for sig, wait in ((signal.SIGTERM, grace_s), (signal.SIGKILL, None)):
        try:
            os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            return
        try:
            proc.wait(timeout=wait)
            return
        except subprocess.TimeoutExpired:
            continue


def stop_runs() -> int:
    """Stops every run this process started that is still going; returns how many."""
    with _LIVE_LOCK:
        live = list(_LIVE)
    for proc in live:
        _stop(proc)
    return len(live)


def _run_logged(cmd: list[str], log_dir: Path, timeout_s: float | None) -> tuple[int, str, float]:
    """Runs ``cmd`` with stdout (and then stderr) appended to ``log_dir/output.log``: ``(exit code, stderr, seconds)``."""
    start = time.perf_counter()
    with open(log_dir / _LOG_FILE, "a") as out:
        proc = _spawn(cmd, out)
        try:
            _, err = proc.communicate(timeout=timeout_s)
            code = proc.returncode
        except subprocess.TimeoutExpired:
            _stop(proc)
            code, err = -1, f"timed out after {timeout_s} s\n{proc.stderr.read() if proc.stderr else ''}"
        finally:
            with _LIVE_LOCK:
                _LIVE.discard(proc)
        out.write(err or "")
    return code, err or "", time.perf_counter() - start


def _record_result(run: RunSpec, run_dir: Path, code: int, err: str, seconds: float, cmd: list[str]) -> RunOutcome:
    """``done.json`` from the run's ``final_policy.pt`` on success, else ``failed.json`` with the stderr tail."""
    final = run_dir / "final_policy.pt"
    if code != 0 or not final.exists():
        message = err[-4000:] if code != 0 else f"exit code 0 but {final} is missing"
        atomic_write_text(json.dumps({"exit_code": code, "stderr_tail": message, "command": cmd}, indent=2),
                          run_dir / FAILED_FILE)
        return RunOutcome(run.run_id, "failed", seconds, message.strip().splitlines()[-1] if message.strip() else "")
    done = read_final_result(final)
    done.update(seconds=seconds, command=cmd)
    (run_dir / FAILED_FILE).unlink(missing_ok=True)
    atomic_write_text(json.dumps(done, indent=2), run_dir / DONE_FILE)
    return RunOutcome(run.run_id, "done", seconds)


def execute_run(run: RunSpec, sweep_dir: str | os.PathLike, *, examples_dir: str | os.PathLike | None = None,
                python: str | None = None, timeout_s: float | None = None) -> RunOutcome:
    """Runs one sweep entry as a subprocess in ``sweep_dir/<run_id>`` unless it is already done.

    The script's own checkpoint makes an interrupted run resume where it stopped. On success
    ``done.json`` records the scalar metrics of the script's ``final_policy.pt`` (the final
    evaluation return, the imitation KL where there is an expert), the wall time and the command; on failure ``failed.json`` keeps the exit code and the
    end of stderr, and the next sweep retries it.
    """
    run_dir = Path(sweep_dir) / run.run_id
    if (run_dir / DONE_FILE).exists():
        return RunOutcome(run.run_id, "skipped")
    run_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(run.to_json(), run_dir / SPEC_FILE)
    cmd = run.command(python or sys.executable, run_dir, Path(examples_dir or default_examples_dir()))
    return _record_result(run, run_dir, *_run_logged(cmd, run_dir, timeout_s), cmd)


def execute_lockstep_group(runs: list[RunSpec], sweep_dir: str | os.PathLike, *,
                           examples_dir: str | os.PathLike | None = None, python: str | None = None,
                           timeout_s: float | None = None) -> list[RunOutcome]:
    """Runs the seeds of one cell that are not done yet in lock-step, in one process (issue 20).

    The group's folder ``<method>/<env>/<setting>/lockstep_seeds<a-b-c>`` holds its checkpoint and
    log; each seed's run goes to its own ``seed<N>`` folder, which then gets its ``done.json``
    (or ``failed.json``) exactly as :func:`execute_run` writes it, so the report reads the seeds
    as single runs. The wall time recorded for each seed is the group's.
    """
    sweep_dir = Path(sweep_dir)
    pending = [r for r in runs if not (sweep_dir / r.run_id / DONE_FILE).exists()]
    outcomes = [RunOutcome(r.run_id, "skipped") for r in runs if r not in pending]
    if not pending:
        return outcomes
    cell = (sweep_dir / pending[0].run_id).parent
    group_dir = cell / ("lockstep_seeds" + "-".join(str(r.seed) for r in pending))
    group_dir.mkdir(parents=True, exist_ok=True)
    for run in pending:
        (sweep_dir / run.run_id).mkdir(parents=True, exist_ok=True)
        atomic_write_text(run.to_json(), sweep_dir / run.run_id / SPEC_FILE)
    cmd = lockstep_command(pending, python or sys.executable, group_dir, Path(examples_dir or default_examples_dir()))
    code, err, seconds = _run_logged(cmd, group_dir, timeout_s)
    return outcomes + [_record_result(run, sweep_dir / run.run_id, code, err, seconds, cmd) for run in pending]


def _tasks(runs: list[RunSpec], lockstep: bool) -> list[tuple[bool, list[RunSpec]]]:
    """The units of work, ``(in lock-step, runs)``: one run each, or with ``lockstep`` the seeds of
    each cell of a method that has a lock-step script together."""
    tasks: dict[tuple, tuple[bool, list[RunSpec]]] = {}
    for r in runs:
        together = lockstep and r.method in LOCKSTEP_SCRIPTS
        key = (r.method, r.env, r.setting_name) if together else (r.run_id,)
        tasks.setdefault(key, (together, []))[1].append(r)
    return list(tasks.values())


def read_final_result(path: Path) -> dict:
    """The scalars of a run's ``final_policy.pt`` (``eval_return``, ``frames`` and any other number saved)."""
    result = torch.load(path, weights_only=True)
    done = {k: (v.item() if isinstance(v, torch.Tensor) else v) for k, v in result.items()
            if isinstance(v, (int, float)) or (isinstance(v, torch.Tensor) and v.numel() == 1)}
    done.update(eval_return=float(result["eval_return"]), frames=int(result.get("frames", 0)))
    return done


def _raise_exit(signum, frame) -> None:
    raise SystemExit(128 + signum)


def run_sweep(
    spec: SweepSpec,
    sweep_dir: str | os.PathLike,
    *,
    backend: str = "local",
    parallel: int = 1,
    examples_dir: str | os.PathLike | None = None,
    ray_address: str | None = None,
    cpus_per_run: float = 1.0,
    timeout_s: float | None = None,
    only: list[str] | None = None,
    methods: list[str] | None = None,
    envs: list[str] | None = None,
    progress: bool = True,
    lockstep: bool | None = None,
) -> list[RunOutcome]:
    """Runs every entry of ``spec`` that is not done yet; returns one outcome per run.

    Each run writes its config (Hydra's ``.hydra/``), metrics (the TorchRL logger's CSVs),
    checkpoint and final policy to ``sweep_dir/<method>/<env>/<setting>/seed<N>/``; a sweep
    that is interrupted and started again skips finished runs and resumes the others.

    Args:
        spec: the sweep.
        sweep_dir: where the run folders go (the spec is copied to ``sweep.json``).

    Keyword Args:
        backend: ``"local"`` runs ``parallel`` subprocesses at a time on this machine;
            ``"ray"`` submits each run as a Ray task needing ``cpus_per_run`` CPUs to the
            cluster at ``ray_address`` (``None``: a local Ray instance), so Ray schedules them
            (every node needs this checkout at the same path, e.g. through a Ray
            ``runtime_env``). Pass ``threads=1`` in the overrides when runs share cores.
        parallel: concurrent runs of the local backend.
        examples_dir: the ``examples/`` folder with the method scripts.
        timeout_s: a run that takes longer is stopped and marked failed.
        only: run only the entries whose ``run_id`` contains every one of these substrings
            (e.g. ``["seed0"]``).
        methods: run only these methods (exact names, e.g. ``["ndi"]``; a substring of ``only``
            would also match every run id containing the task's name).
        envs: run only these tasks (exact Gymnasium ids, e.g. ``["Hopper-v5"]``).
        progress: a progress bar over runs.
        lockstep: train the seeds of each cell in one process where the method has a lock-step
            script (:func:`execute_lockstep_group`); ``None``: the spec's ``lockstep``. Give such
            a group the cores of ``parallel`` single runs (its ``threads`` override).
    """
    if backend not in ("local", "ray"):
        raise ValueError(f"backend must be 'local' or 'ray', got {backend!r}.")
    if parallel < 1:
        raise ValueError(f"parallel must be >= 1, got {parallel}.")
    sweep_dir = Path(sweep_dir)
    sweep_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(json.dumps(spec.__dict__, indent=2, sort_keys=True, default=str), sweep_dir / SWEEP_FILE)
    for name, wanted, known in (("methods", methods, spec.methods), ("envs", envs, spec.envs)):
        unknown = sorted(set(wanted or []) - set(known))
        if unknown:
            raise ValueError(f"{name} {unknown} are not in sweep {spec.name!r}, whose {name} are {list(known)}.")
    runs = [r for r in spec.runs() if all(part in r.run_id for part in (only or []))
            and (not methods or r.method in methods) and (not envs or r.env in envs)]
    if not runs:
        raise ValueError(f"No run of sweep {spec.name!r} matches only={only}, methods={methods}, envs={envs}.")
    if backend == "ray" and parallel != 1:
        log.warning("parallel=%d is ignored with backend='ray': Ray schedules the runs (cpus_per_run=%s)",
                    parallel, cpus_per_run)
    kwargs = {"examples_dir": str(examples_dir) if examples_dir else None, "timeout_s": timeout_s}
    tasks = _tasks(runs, spec.lockstep if lockstep is None else lockstep)

    def execute(task: tuple[bool, list[RunSpec]], **kw) -> list[RunOutcome]:
        together, task_runs = task
        return execute_lockstep_group(task_runs, sweep_dir, **kw) if together else [execute_run(task_runs[0], sweep_dir, **kw)]

    bar = tqdm(total=len(runs), desc=f"sweep {spec.name}", disable=not progress)
    outcomes: list[RunOutcome] = []

    def record(outcome: RunOutcome) -> None:
        outcomes.append(outcome)
        bar.update(1)
        level = logging.WARNING if outcome.status == "failed" else logging.INFO
        log.log(level, "%s: %s (%.0f s) %s", outcome.run_id, outcome.status, outcome.seconds, outcome.message)

    if backend == "local":
        # SIGTERM (kill, a scheduler's stop) ends the sweep like Ctrl-C: its runs are stopped first
        previous = signal.signal(signal.SIGTERM, _raise_exit) if threading.current_thread() is threading.main_thread() else None
        try:
            with ThreadPoolExecutor(max_workers=parallel) as pool:  # threads only wait on subprocesses
                try:
                    for outcomes_of_task in pool.map(lambda t: execute(t, **kwargs), tasks):
                        for outcome in outcomes_of_task:
                            record(outcome)
                finally:
                    if stop_runs():  # an exception or a signal: leave no run behind
                        log.warning("sweep %s interrupted: its running runs were stopped", spec.name)
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
    else:
        try:
            import ray
        except ImportError as err:
            raise ImportError("backend='ray' needs Ray: pip install 'torchrl-ndi[sweep]' (or pip install ray).") from err
        if not ray.is_initialized():
            ray.init(address=ray_address, include_dashboard=False, log_to_driver=False)
        remote = ray.remote(num_cpus=cpus_per_run)(execute)
        pending = [remote.remote(t, **kwargs) for t in tasks]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for outcome in ray.get(ready[0]):
                record(outcome)
    bar.close()
    order = {r.run_id: i for i, r in enumerate(runs)}
    return sorted(outcomes, key=lambda o: order[o.run_id])
