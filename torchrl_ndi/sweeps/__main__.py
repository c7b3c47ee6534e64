"""``python -m torchrl_ndi.sweeps run SPEC.yaml --out DIR`` and ``python -m torchrl_ndi.sweeps report DIR``."""
from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from torchrl_ndi.sweeps.report import write_report
from torchrl_ndi.sweeps.runner import SWEEP_FILE, run_sweep
from torchrl_ndi.sweeps.spec import SweepSpec


def _recorded_spec(sweep_dir: str) -> dict:
    """The spec a sweep ran with (its ``sweep.json``), or ``{}`` for a folder without one."""
    path = Path(sweep_dir) / SWEEP_FILE
    if not path.exists():
        return {}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"{path} is not valid JSON ({err}); delete it or pass --threshold and --title.") from err


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m torchrl_ndi.sweeps", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run (or resume) a sweep, then write its report")
    run.add_argument("spec", help="a sweep YAML file, e.g. benchmarks/tiers/smoke.yaml")
    run.add_argument("--out", required=True, help="the sweep folder")
    run.add_argument("--backend", choices=["local", "ray"], default="local")
    run.add_argument("--parallel", type=int, default=1, help="concurrent runs (local backend)")
    run.add_argument("--ray-address", default=None, help="a Ray cluster address (default: local Ray)")
    run.add_argument("--cpus-per-run", type=float, default=1.0)
    run.add_argument("--examples-dir", default=None, help="the examples/ folder of a source checkout")
    run.add_argument("--timeout", type=float, default=None, help="seconds before a run is stopped")
    run.add_argument("--only", nargs="+", default=None, help="run only run ids containing all these substrings")
    run.add_argument("--methods", nargs="+", default=None, help="run only these methods (exact names)")
    run.add_argument("--envs", nargs="+", default=None, help="run only these tasks (exact Gymnasium ids)")
    run.add_argument("--lockstep", action="store_true", default=None,
                     help="train each cell's seeds in one process where the method has a lock-step script "
                          "(default: the spec's lockstep key)")
    report = sub.add_parser("report", help="write the tables and curves of a sweep folder")
    report.add_argument("sweep_dir")
    report.add_argument("--out", default=None, help="where to write (default: the sweep folder)")
    report.add_argument("--threshold", type=float, default=None,
                        help="normalised score for 'steps to' (default: the sweep's threshold_fraction, else 1)")
    report.add_argument("--title", default=None, help="(default: the sweep's name)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")

    if args.command == "run":
        spec = SweepSpec.from_yaml(args.spec)
        outcomes = run_sweep(spec, args.out, backend=args.backend, parallel=args.parallel,
                             examples_dir=args.examples_dir, ray_address=args.ray_address,
                             cpus_per_run=args.cpus_per_run, timeout_s=args.timeout, only=args.only,
                             methods=args.methods, envs=args.envs, lockstep=args.lockstep)
        path = write_report(args.out, threshold_fraction=spec.threshold_fraction, title=spec.name)
        failed = [o for o in outcomes if o.status == "failed"]
        logging.info("report written to %s; %d run(s) failed", path, len(failed))
        return 1 if failed else 0
    recorded = _recorded_spec(args.sweep_dir)
    threshold = args.threshold if args.threshold is not None else recorded.get("threshold_fraction", 1.0)
    path = write_report(args.sweep_dir, out_dir=args.out, threshold_fraction=threshold,
                        title=args.title or recorded.get("name"))
    logging.info("report written to %s", path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
