"""Writes the intersphinx inventories of torch, TorchRL and tensordict into ``docs/inventories/``.

The docs link every torch / TorchRL / tensordict name to its page in those projects' online
docs through ``sphinx.ext.intersphinx``. Intersphinx reads each project's ``objects.inv``, which
it normally downloads at build time; the build machines here reach the package registries
only, so the inventories are built from the installed packages instead and committed:

    python docs/make_inventories.py

Each public class and function of the listed modules is recorded under the name users import
it by (``torchrl.objectives.SACLoss``) and under its defining module's name
(``torchrl.objectives.sac.SACLoss``, what autodoc writes for a type hint), pointing at the page
that project's own autosummary generates for it.
"""
from __future__ import annotations

import importlib
import inspect
import zlib
from pathlib import Path

OUT = Path(__file__).resolve().parent / "inventories"

#: project -> (its stable docs, the page of one object relative to them, the modules to index)
PROJECTS = {
    "torch": ("https://docs.pytorch.org/docs/stable/", "generated/{name}.html#{name}",
              ["torch", "torch.nn", "torch.nn.functional", "torch.optim", "torch.distributions", "torch.utils.data"]),
    "torchrl": ("https://docs.pytorch.org/rl/stable/", "reference/generated/{name}.html#{name}",
                ["torchrl.envs", "torchrl.envs.transforms", "torchrl.envs.utils", "torchrl.data",
                 "torchrl.data.replay_buffers", "torchrl.data.datasets", "torchrl.objectives", "torchrl.modules",
                 "torchrl.collectors", "torchrl.record.loggers"]),
    "tensordict": ("https://docs.pytorch.org/tensordict/stable/", "reference/generated/{name}.html#{name}",
                   ["tensordict", "tensordict.nn", "tensordict.utils"]),
}
#: torch objects documented on a page of their own rather than under generated/
TORCH_SPECIAL = {"torch.Tensor": "tensors.html#torch.Tensor", "torch.device": "tensor_attributes.html#torch.device",
                 "torch.dtype": "tensor_attributes.html#torch.dtype"}


def _entries(project: str, pattern: str, modules: list[str]) -> dict[str, tuple[str, str]]:
    """``{name: (role, uri)}`` of a project's public classes and functions."""
    found: dict[str, tuple[str, str]] = {}
    for module_name in modules:
        module = importlib.import_module(module_name)
        names = getattr(module, "__all__", None) or [n for n in dir(module) if not n.startswith("_")]
        for attr in names:
            obj = getattr(module, attr, None)
            if not (inspect.isclass(obj) or inspect.isfunction(obj) or inspect.isbuiltin(obj)):
                continue
            if not getattr(obj, "__module__", "").split(".")[0] == project:
                continue  # re-exported from another project
            public = f"{module_name}.{attr}"
            role = "class" if inspect.isclass(obj) else "function"
            uri = TORCH_SPECIAL.get(public) or pattern.format(name=public)
            found.setdefault(public, (role, uri))
            defined = f"{obj.__module__}.{getattr(obj, '__qualname__', attr)}"
            found.setdefault(defined, (role, uri))  # autodoc's name for a type hint
    return found


def write_inventory(project: str, version: str, entries: dict[str, tuple[str, str]], path: Path) -> None:
    header = (f"# Sphinx inventory version 2\n# Project: {project}\n# Version: {version}\n"
              "# The remainder of this file is compressed using zlib.\n").encode()
    body = "".join(f"{name} py:{role} 1 {uri} -\n" for name, (role, uri) in sorted(entries.items())).encode()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".inv.tmp")
    tmp.write_bytes(header + zlib.compress(body, 9))
    tmp.replace(path)


def main() -> None:
    for project, (_, pattern, modules) in PROJECTS.items():
        version = importlib.import_module(project).__version__
        entries = _entries(project, pattern, modules)
        write_inventory(project, version, entries, OUT / f"{project}.inv")
        print(f"{project} {version}: {len(entries)} names -> {OUT / f'{project}.inv'}")


if __name__ == "__main__":
    main()
