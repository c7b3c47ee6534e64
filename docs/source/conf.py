"""Sphinx configuration of torchrl-ndi (API reference + executed sphinx-gallery tutorials)."""
from __future__ import annotations

import os
from pathlib import Path
import sys
import warnings

sys.path.insert(0, os.path.abspath("../.."))
os.environ.setdefault("MPLBACKEND", "Agg")
warnings.filterwarnings("ignore", category=FutureWarning)
warnings.filterwarnings("ignore", category=DeprecationWarning)

project = "torchrl-ndi"
author = "torchrl-ndi developers"
copyright = "2026, torchrl-ndi developers"
release = "0.1.0"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
    "sphinx.ext.intersphinx",
    "sphinx_gallery.gen_gallery",
    "myst_parser",  # the committed result tables (Markdown) render as tables on the Results page
]
autosummary_generate = True
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_inherit_docstrings = False
napoleon_google_docstring = True
napoleon_numpy_docstring = False
# TorchRL/torch base classes referenced in signatures are not documented here
# Links to torch, TorchRL and tensordict. Their inventories are built from the installed packages
# and committed (docs/make_inventories.py), because the build machines cannot download them.
intersphinx_mapping = {
    project: (url, str(Path(__file__).resolve().parents[1] / "inventories" / f"{project}.inv"))
    for project, url in (("torch", "https://docs.pytorch.org/docs/stable/"),
                         ("torchrl", "https://docs.pytorch.org/rl/stable/"),
                         ("tensordict", "https://docs.pytorch.org/tensordict/stable/"))
}
nitpicky = False
suppress_warnings = ["autodoc.import_object"]

sphinx_gallery_conf = {
    "examples_dirs": ["../tutorials"],
    "gallery_dirs": ["auto_tutorials"],
    "filename_pattern": r"/tutorial_",
    "download_all_examples": False,
    "abort_on_example_error": True,
    "plot_gallery": "True",
}

html_theme = "furo"
html_title = "torchrl-ndi"
exclude_patterns = ["_build"]



def _result_report_directive():
    """``.. result-report:: path.md``: a committed result report (Markdown) rendered in place.

    Its tables render as tables (MyST), and its images, which point next to the report, are
    rebased so they resolve from the including page.
    """
    import os
    import re
    from pathlib import Path

    from docutils import utils
    from myst_parser.parsers.sphinx_ import MystParser
    from sphinx.util.docutils import SphinxDirective

    class ResultReport(SphinxDirective):
        required_arguments = 1

        def run(self):
            _, path = self.env.relfn2path(self.arguments[0])
            self.env.note_dependency(path)
            path = Path(path)
            page_dir = (Path(self.env.srcdir) / self.env.docname).parent
            base = os.path.relpath(path.parent, page_dir)
            text = re.sub(r"(!\[[^\]]*\]\()(?!https?:|/)([^)]+)\)", lambda m: f"{m.group(1)}{base}/{m.group(2)})",
                          path.read_text())
            document = utils.new_document(str(path), self.state.document.settings)
            MystParser().parse(text, document)
            return document.children

    return ResultReport


def setup(app):
    app.add_directive("result-report", _result_report_directive())
