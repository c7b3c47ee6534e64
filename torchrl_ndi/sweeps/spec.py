"""What a sweep runs: methods x tasks x seeds x settings, each run one example script with overrides."""
from __future__ import annotations

import hashlib
import itertools
import json
import os
import re
import sysconfig
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import OmegaConf

__all__ = ["METHOD_SCRIPTS", "LOCKSTEP_SCRIPTS", "RunSpec", "SweepSpec", "default_examples_dir", "lockstep_command",
           "setting_folder"]

#: The example script behind each method name, in ``examples/``.
METHOD_SCRIPTS: dict[str, str] = {
    "ndi": "ndi_sac.py",
    "sac": "train_expert.py",  # the oracle: SAC on the env's own reward, with the same learner
    "bc": "bc.py",
    "gail": "gail_sac.py",
    "red": "red_sac.py",
    "value_dice": "value_dice.py",
    "room_world": "room_world.py",  # Table 4; its "return" is the number of rooms visited
}

#: The lock-step script of each method that has one (issue 20): K seeds of a cell in one process.
LOCKSTEP_SCRIPTS: dict[str, str] = {
    "sac": "train_expert_lockstep.py",
    "ndi": "ndi_sac_lockstep.py",
    "red": "red_sac_lockstep.py",
    "gail": "gail_sac_lockstep.py",
}


#: Where a wheel installs the example scripts and their configs, under the install prefix.
INSTALLED_EXAMPLES = Path("share") / "torchrl-ndi" / "examples"


def default_examples_dir() -> Path:
    """The folder of the method scripts: the source checkout's or the copy a wheel installed.

    In order: ``examples/`` next to the package (a clone, ``pip install -e .``); then
    ``<prefix>/share/torchrl-ndi/examples``, where ``pip install`` of a wheel or an sdist puts
    them (setup.cfg's ``data_files``), with the prefix found from the package's own location
    (``<prefix>/lib/pythonX.Y/site-packages/torchrl_ndi``) and then from ``sysconfig``. The
    first that holds ``ndi_sac.py`` is returned; if none does, the checkout's path, which the
    callers name in their error.

    Examples:
        >>> from torchrl_ndi.sweeps import default_examples_dir
        >>> (default_examples_dir() / "ndi_sac.py").is_file()
        True
    """
    package = Path(__file__).resolve().parents[1]
    candidates = [package.parent / "examples"]
    if len(package.parents) > 3:  # <prefix>/lib/pythonX.Y/site-packages/torchrl_ndi
        candidates.append(package.parents[3] / INSTALLED_EXAMPLES)
    candidates.append(Path(sysconfig.get_path("data")) / INSTALLED_EXAMPLES)
    for folder in candidates:
        if (folder / METHOD_SCRIPTS["ndi"]).is_file():
            return folder
    return candidates[0]


def _slug(value: Any) -> str:
    return re.sub(r"[^A-Za-z0-9._=+-]+", "-", str(value)).strip("-")


def setting_folder(setting_name: str) -> str:
    """The folder of a setting in a run id: :attr:`RunSpec.setting_name` slugged, long ones hashed.

    Examples:
        >>> from torchrl_ndi.sweeps import setting_folder
        >>> setting_folder("density.model=made,reward.critic=adaptive")
        'density.model=made-reward.critic=adaptive'
    """
    setting = _slug(setting_name)
    if len(setting) > 80:
        setting = setting[:60] + "-" + hashlib.sha1(setting.encode()).hexdigest()[:10]
    return setting


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep: a method on a task with a seed and Hydra overrides.

    Attributes:
        method: a key of :data:`METHOD_SCRIPTS`.
        env: the Gymnasium id (``env.name``).
        seed: the run's seed.
        settings: the swept overrides of this run (``{"demonstrations.num_trajectories": 4}``),
            part of its identity.
        overrides: fixed overrides (budgets, sizes); not part of its identity.
    """

    method: str
    env: str
    seed: int
    settings: dict[str, Any] = field(default_factory=dict)
    overrides: dict[str, Any] = field(default_factory=dict)

    @property
    def setting_name(self) -> str:
        """``key=value`` pairs of the swept settings, or ``default``."""
        return ",".join(f"{k}={v}" for k, v in sorted(self.settings.items())) or "default"

    @property
    def run_id(self) -> str:
        """A stable folder name: ``method/env/setting/seedN`` (long settings hashed)."""
        return f"{self.method}/{_slug(self.env)}/{setting_folder(self.setting_name)}/seed{self.seed}"

    def command(self, python: str, run_dir: Path, examples_dir: Path) -> list[str]:
        """The command line: the method's script, its run folder, the overrides."""
        script = examples_dir / METHOD_SCRIPTS[self.method]
        if not script.exists():
            raise FileNotFoundError(f"{script} does not exist: the sweep runs the example scripts of a source "
                                    "checkout; pass examples_dir=... (--examples-dir) pointing at its examples/.")
        values = {**self.overrides, **self.settings, "env.name": self.env, "seed": self.seed}
        args = [f"{k}={_hydra_value(v)}" for k, v in values.items()]
        # quoted: Hydra's override grammar would read the '=' of a setting's folder name
        return [python, str(script), f"hydra.run.dir='{run_dir}'", *args]

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=True)


def lockstep_command(runs: list[RunSpec], python: str, group_dir: Path, examples_dir: Path) -> list[str]:
    """One command that trains the seeds of ``runs`` -- one cell: the same method, task and settings --
    in lock-step (the method's :data:`LOCKSTEP_SCRIPTS` script), the group's folder ``group_dir``.

    The script writes each seed's run beside ``group_dir``, in the ``seed<N>`` folder that the
    seed's own :meth:`RunSpec.run_id` names.

    Raises:
        ValueError: the runs are not one cell, or the method has no lock-step script.
    """
    first = runs[0]
    if any((r.method, r.env, r.settings, r.overrides) != (first.method, first.env, first.settings, first.overrides)
           for r in runs):
        raise ValueError("Lock-step runs must share the method, task, settings and overrides (one cell).")
    if first.method not in LOCKSTEP_SCRIPTS:
        raise ValueError(f"{first.method!r} has no lock-step script; methods with one: {sorted(LOCKSTEP_SCRIPTS)}.")
    script = examples_dir / LOCKSTEP_SCRIPTS[first.method]
    if not script.exists():
        raise FileNotFoundError(f"{script} does not exist; pass examples_dir=... (--examples-dir).")
    values = {**first.overrides, **first.settings, "env.name": first.env,
              "lockstep.seeds": [r.seed for r in runs], "seed": first.seed}
    # each seed's folder is the sweep's seed<N> (quoted: braces open a dict in Hydra's override grammar)
    return [python, str(script), f"hydra.run.dir='{group_dir}'", "lockstep.seed_dir='seed{seed}'",
            *(f"{k}={_hydra_value(v)}" for k, v in values.items())]


def _hydra_value(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_hydra_value(v) for v in value) + "]"
    if value is None:
        return "null"
    if isinstance(value, bool):
        return str(value).lower()
    return str(value)


@dataclass
class SweepSpec:
    """The cartesian product ``methods x envs x seeds x grid``, with overrides.

    Attributes:
        name: the sweep's name (its reports are titled with it).
        methods: method names (keys of :data:`METHOD_SCRIPTS`).
        envs: Gymnasium ids.
        seeds: seeds.
        grid: ``{override key: [values]}``, swept as a product (e.g. demonstrations,
            ``reward.lambda_f``, ``bc_pretrain.epochs``); a key a method's config lacks is
            given only to methods listed in ``grid_methods[key]`` when that is set. A value
            that is a mapping sets several overrides under its key at once, e.g.
            ``{"sac": [{"implementation": "fused"}, {"implementation": "torchrl",
            "lean_policy": False}]}``.
        grid_methods: ``{override key: [methods]}``: restricts a grid key to some methods.
        overrides: fixed overrides for every run (budgets, network sizes, ``threads``).
        method_overrides: ``{method: {key: value}}``, fixed per method.
        threshold_fraction: the fraction of the expert's return behind "steps to expert
            level" (Table 9) in the report.
        lockstep: train the seeds of each cell in one process where the method has a lock-step
            script (:data:`LOCKSTEP_SCRIPTS`; the others run seed by seed). Off by default: single
            runs stay the default until lock-step runs are shown to learn alike (issue 20).

    Examples:
        >>> from torchrl_ndi.sweeps import SweepSpec
        >>> spec = SweepSpec(name="demo", methods=["bc", "ndi"], envs=["torchrl_ndi/PointReach-v0"],
        ...                  seeds=[0, 1], grid={"reward.lambda_f": [0.0, 0.005]},
        ...                  grid_methods={"reward.lambda_f": ["ndi"]})
        >>> [r.run_id for r in spec.runs()][:3]
        ['bc/torchrl_ndi-PointReach-v0/default/seed0', 'bc/torchrl_ndi-PointReach-v0/default/seed1', 'ndi/torchrl_ndi-PointReach-v0/reward.lambda_f=0.0/seed0']
    """

    name: str
    methods: list[str]
    envs: list[str]
    seeds: list[int]
    grid: dict[str, list[Any]] = field(default_factory=dict)
    grid_methods: dict[str, list[str]] = field(default_factory=dict)
    overrides: dict[str, Any] = field(default_factory=dict)
    method_overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    threshold_fraction: float = 1.0
    lockstep: bool = False

    def __post_init__(self) -> None:
        unknown = [m for m in [*self.methods, *self.method_overrides,
                               *itertools.chain(*self.grid_methods.values())] if m not in METHOD_SCRIPTS]
        if unknown:
            raise ValueError(f"Unknown methods {sorted(set(unknown))}; choose from {sorted(METHOD_SCRIPTS)}.")
        for name, values in (("methods", self.methods), ("envs", self.envs), ("seeds", self.seeds)):
            if not values:
                raise ValueError(f"A sweep needs at least one entry in {name}.")
        for key, values in self.grid.items():
            if not isinstance(values, (list, tuple)) or not values:
                raise ValueError(f"grid[{key!r}] must be a non-empty list of values, got {values!r}.")
        stray = set(self.grid_methods) - set(self.grid)
        if stray:
            raise ValueError(f"grid_methods names keys that are not in grid: {sorted(stray)}.")
        if not 0 < self.threshold_fraction <= 1.5:
            raise ValueError(f"threshold_fraction must be in (0, 1.5], got {self.threshold_fraction}.")

    @classmethod
    def from_yaml(cls, path: str | os.PathLike) -> SweepSpec:
        """Reads a sweep file (see ``benchmarks/tiers/*.yaml``)."""
        path = Path(path)
        if not path.exists():
            raise FileNotFoundError(f"No sweep file at {path}.")
        data = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
        if not isinstance(data, dict):
            raise ValueError(f"{path} must hold a mapping with name, methods, envs and seeds.")
        try:
            return cls(**data)
        except TypeError as err:
            raise ValueError(f"{path}: {err}. Valid keys: {sorted(cls.__dataclass_fields__)}.") from err

    def runs(self) -> list[RunSpec]:
        """Every run, in a stable order (method, env, setting, seed)."""
        out = []
        for method in self.methods:
            keys = [k for k in self.grid if method in self.grid_methods.get(k, [method])]
            overrides = {**self.overrides, **self.method_overrides.get(method, {})}
            for env in self.envs:
                for values in itertools.product(*(self.grid[k] for k in keys)):
                    settings = {}
                    for key, value in zip(keys, values):
                        # a mapping bundles overrides under its key: {sac: [{implementation: torchrl, ...}]}
                        settings.update({f"{key}.{k}": v for k, v in value.items()} if isinstance(value, dict)
                                        else {key: value})
                    for seed in self.seeds:
                        out.append(RunSpec(method, env, int(seed), settings, overrides))
        return out
