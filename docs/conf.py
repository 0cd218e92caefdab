"""Sphinx configuration of the pfem_skfem documentation.

Build with ``sphinx-build -W -b html docs docs/_build`` (``pip install -e ".[docs]"``). The
tutorials (``tutorials/*.py``, jupytext py:percent with Markdown cells) are converted at build time
into sphinx-gallery scripts whose text blocks include their Markdown through MyST
(``docs/_gallery_hooks.py``), then executed in quick mode (``PFEM_TUTORIAL_QUICK=1``); each figure a
tutorial leaves open is shown under the cell that drew it. No warning class is suppressed.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("PFEM_TUTORIAL_QUICK", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")

import pfem_skfem  # noqa: E402

project = "pfem_skfem"
author = "pfem_skfem contributors"
copyright = "pfem_skfem contributors"
release = version = pfem_skfem.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "_tutorials_src/**", "**/*.ipynb", "**/*.py.md5", "**/*.zip"]
html_theme = "alabaster"
html_theme_options = {"description": "explicit and implicit PFEM for metal cutting",
                      "page_width": "1100px"}
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]

autosummary_generate = True
# a subpackage re-exports its modules' names in __all__: document each object once, in its module
autodoc_default_options = {"members": True, "show-inheritance": False, "ignore-module-all": True}
# the types of the signatures, shown in the signature: the docstrings' Parameters sections give the
# units and meaning beside them ("description" would add a second, untyped parameter list)
autodoc_typehints = "signature"
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
# The public API a notebook uses has full numpydoc sections, and the -W build keeps it so: a
# parameter missing from (PR01) or unknown to (PR02) its Parameters section, or a missing Returns
# section (RT01), fails the build. Validated are these objects only; the rest of the package
# (internal helpers) is not held to it yet.
_VALIDATED = (
    "pfem_skfem.cutting.scene.loader.load_scene",
    "pfem_skfem.cutting.scene.loader.Scene",
    "pfem_skfem.cutting.scene.loader.Scene.replace",
    "pfem_skfem.cutting.run.launch.run_scene",
    "pfem_skfem.cutting.run.driver.CuttingRun",
    "pfem_skfem.cutting.run.driver.CuttingRun.run",
    "pfem_skfem.contact.tool.Tool",
    "pfem_skfem.material.johnson_cook.JohnsonCook",
    "pfem_skfem.material.johnson_cook.JohnsonCook.replace",
    "pfem_skfem.integrators.base.TimeIntegrator.advance",
    "pfem_skfem.integrators.base.TimeIntegrator.step_size",
    "pfem_skfem.integrators.explicit.ExplicitIntegrator",
    "pfem_skfem.integrators.explicit.ExplicitIntegrator.advance",
    "pfem_skfem.integrators.explicit.ExplicitIntegrator.step_size",
    "pfem_skfem.integrators.implicit.ImplicitIntegrator",
    "pfem_skfem.integrators.implicit.ImplicitIntegrator.advance",
    "pfem_skfem.integrators.implicit.ImplicitIntegrator.step_size",
    "pfem_skfem.io.force_log.read_forces",
    "pfem_skfem.cutting.saved.replot.plot_run",
)
numpydoc_validation_checks = {"PR01", "PR02", "RT01"}
numpydoc_validation_exclude = {"^(?!(" + "|".join(re.escape(n) for n in _VALIDATED) + ")$)"}


# ---------------------------------------------------------------------- tutorials -> gallery
# the converter and the per-tutorial hook live in an importable module (docs/_gallery_hooks.py):
# the configuration names the hook by its qualified name, so that Sphinx can pickle it
sys.path.insert(0, str(DOCS))
import _gallery_hooks  # noqa: E402

_gallery_hooks.write_gallery_sources()

sphinx_gallery_conf = {
    "examples_dirs": str(_gallery_hooks.SRC),
    "gallery_dirs": "tutorials",
    "filename_pattern": r"tutorial_",
    # the tutorials leave their figures open: sphinx-gallery's scraper shows each under the cell
    # that drew it and closes it, as Jupyter does
    "image_scrapers": ("matplotlib",),
    # a matplotlib animation left in a tutorial's globals is shown as a player (tutorial 06: the
    # chip forming), the others as images
    "matplotlib_animations": True,
    # "matplotlib": rcParams back to their defaults and figures closed before each tutorial
    "reset_modules": ("matplotlib", "_gallery_hooks.reset_tutorial"),
    "download_all_examples": False,
    "plot_gallery": "True",
    "abort_on_example_error": True,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
}


# ---------------------------------------------------------------------- docstrings as written
_CODE = re.compile(r"(``.*?``)")


def _plain_text_docstring(app, what, name, obj, options, lines):
    """Read the package's plain-text notation as meant, not as reST markup.

    * ``|x|`` is an absolute value or a norm, not a substitution: the bars are escaped (outside
      inline literals and tables).
    * A line ending in one colon, a blank line, then a more indented block (a formula display) is
      a literal block: the colon is doubled.
    """
    for k, line in enumerate(lines):
        if "|" in line and not re.match(r"\s*(\| |\+[-=])", line):  # not a line block or table
            lines[k] = "".join(part if part.startswith("``") else part.replace("|", "\\|")
                               for part in _CODE.split(line))
    for k in range(len(lines) - 2):
        line = lines[k].rstrip()
        if (line.endswith(":") and not line.endswith("::") and not lines[k + 1].strip()
                and lines[k + 2].strip()):
            indent = len(lines[k]) - len(lines[k].lstrip())
            if len(lines[k + 2]) - len(lines[k + 2].lstrip()) > indent:
                lines[k] = line + ":"


def _skip_foreign(app, what, name, obj, skip, options):
    """Members imported from other packages (e.g. scipy's cKDTree) are documented there."""
    module = getattr(obj, "__module__", None)
    if isinstance(module, str) and not module.startswith("pfem_skfem") and what == "module":
        return True
    return None


def setup(app):
    app.connect("autodoc-process-docstring", _plain_text_docstring, priority=400)
    app.connect("autodoc-skip-member", _skip_foreign)
