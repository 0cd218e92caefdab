"""The documentation: README promises, the physics page every docstring cites, the Sphinx site.

The site build runs the seven tutorials on their quick settings (≈ 1 min on 2 cores) and is skipped
where Sphinx and its extensions are not installed (``pip install -e ".[docs]"``).
"""

import ast
import importlib.util
import os
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

import pfem_skfem.io as pio

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
PHYSICS = ROOT / "docs" / "physics.md"
OLD_DOC = "DESIGN" + ".md"  # the physics document's old name (spelled so that this file is no hit)


def test_readme_keeps_the_two_commands_and_states_what_it_promises():
    for command in (
        "python3 -m venv .venv && . .venv/bin/activate && pip install -e . && pfem-skfem run",
        'python3 -m venv .venv && . .venv/bin/activate && pip install -e ".[test]" && python -m pytest',
    ):
        assert f"```bash\n{command}\n```" in README
    assert "Python ≥ 3.11" in README
    setup = (ROOT / "setup.cfg").read_text()
    assert "python_requires = >=3.11" in setup
    # the paper whose tables are reproduced, with its DOI
    assert "Rodríguez" in README and "Computational Particle" in README
    assert "10.1007/s40571-021-00439-5" in README
    # no hand-copied demo run time: the time is measured (summary.json) or estimated (check)
    assert "about a minute" not in README and "wall_time_s" in README


def test_readme_field_table_matches_the_written_fields():
    rows = {}
    for line in README.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[1] in ("point", "cell"):
            for name in re.findall(r"`([^`]+)`", cells[0]):
                rows[name] = (cells[1], cells[2])
    assert rows == {name: (loc, unit) for name, (loc, unit, _) in pio.FIELDS.items()}


def test_readme_python_example_names_exist():
    block = README.split("## From Python (a notebook)", 1)[1].split("```python\n", 1)[1]
    code = block.split("```", 1)[0]
    tree = ast.parse(code)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            module = importlib.import_module(node.module)
            for alias in node.names:
                assert hasattr(module, alias.name), f"{node.module}.{alias.name}"


def _physics_sections():
    return {int(m) for m in re.findall(r"^## (\d+)\. ", PHYSICS.read_text(), flags=re.M)}


def test_every_physics_reference_points_to_a_section():
    sections = _physics_sections()
    assert sections == set(range(1, 10))
    text = PHYSICS.read_text()
    for eq in ("Eq. 3a", "Eq. 4", "Eqs. 77–80", "Eq. 86", "Eq. 69", "Eq. 76", "Eqs. 88–92"):
        assert re.search(re.escape(eq) + r"(?![0-9])", text), eq     # "Eq. 4" is not "Eq. 47"
    cited, missing = 0, []
    files = [ROOT / "README.md"] + [p for folder in ("pfem_skfem", "tests", "tutorials", "validation",
                                                    "benchmarks", "docs")
                                    for ext in ("*.py", "*.md", "*.toml")
                                    for p in (ROOT / folder).rglob(ext)]
    for path in files:
        if "_build" in path.parts or "_tutorials_src" in path.parts:
            continue
        src = path.read_text()
        assert OLD_DOC not in src, f"{path} cites {OLD_DOC}, which is not in the repository"
        for m in re.finditer(r"docs/physics\.md §(\d+)(?:[–-](\d+))?", src):
            cited += 1
            for n in {int(m.group(1)), int(m.group(2) or m.group(1))}:
                if n not in sections:
                    missing.append(f"{path.name}: §{n}")
    assert cited > 40 and not missing


def test_physics_equations_are_latex_numbered_as_the_paper_numbers_them():
    """Every displayed equation of the physics page is LaTeX ($$ … $$) with a MyST target and one
    \tag: the paper's number, or T1, T2, … in order for the displays the paper does not number.
    No prose maths is left outside the math markup."""
    text = PHYSICS.read_text()
    displays = re.findall(r"^ *\(([\w-]+)\)=\n *\$\$(.*?)\$\$", text, flags=re.M | re.S)
    assert len(displays) == text.count("$$") // 2 > 30      # a target before every display
    tags = []
    for label, tex in displays:
        tag = re.findall(r"\\tag\{([^}]*)\}", tex)
        assert len(tag) == 1, label
        tags.append(tag[0])
        assert label == "eq-" + tag[0].split(",")[0].lower(), (label, tag[0])
        # Sphinx wraps a display holding \\ in a split environment, where \tag is an error
        assert "\\\\" not in tex, label
        assert re.fullmatch(r"T\d+|\d{1,2}[a-c]?(, [a-c])?", tag[0]), tag[0]
    assert len(set(tags)) == len(tags)
    ours = [t for t in tags if t.startswith("T")]
    assert ours == [f"T{k}" for k in range(1, len(ours) + 1)]
    prose = re.sub(r"\$\$.*?\$\$|\$[^$]+\$|`[^`]*`", "", text, flags=re.S)
    assert not re.findall(r".{0,30}(?:[√∫‖∇∂Δσεθκνηαβγρτ]|[ēėᵖᵉ]|_\{).{0,30}", prose)


def _has(module):
    return importlib.util.find_spec(module) is not None


DOCS_EXTRA = all(_has(m) for m in ("sphinx", "sphinx_gallery", "numpydoc", "myst_parser"))
needs_docs = pytest.mark.skipif(not DOCS_EXTRA,
                                reason="the docs extra is not installed (pip install -e '.[docs]')")

# Where each tutorial's figures belong: {tutorial: {section heading: figures drawn in it}}. A
# figure drawn at the end of a script (a `__main__` block after the last section) or collected in
# a later cell lands in the wrong section and fails this.
FIGURES_BY_SECTION = {
    "01": {"1. The Johnson–Cook flow stress": 1},
    "02": {"Convergence study": 1, "The pressure field": 1},
    "03": {"Implicit runs with growing steps": 1, "Period error on a single-DOF oscillator": 1},
    "04": {"1. The tool: regions, signed distance, normals": 1,
           "2. One contact object for both integrators": 1},
    "05": {"2. Constrained Delaunay vs alpha shape": 1, "4. Closest-point transfer": 1,
           "5. Many remeshes: the area stays put": 1},
    "06": {"3. Forces": 2, "4. The chip": 3},
    "07": {"4. Error against cost": 1},
}
# the animations of the site (sphinx-gallery's player of a matplotlib animation), by section
ANIMATIONS_BY_SECTION = {"06": {"Watch the chip form": 1}}


def _gallery_hooks():
    spec = importlib.util.spec_from_file_location("_gallery_hooks",
                                                  ROOT / "docs" / "_gallery_hooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_conf_suppresses_no_warning_class():
    """The -W build is only a check if no warning class is silenced."""
    tree = ast.parse((ROOT / "docs" / "conf.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "suppress_warnings"
                                                for t in node.targets):
            assert isinstance(node.value, (ast.List, ast.Tuple)) and not node.value.elts, \
                ast.unparse(node)


def _conf_literal(name):
    """The literal value assigned to ``name`` in docs/conf.py (read, not executed: executing the
    configuration converts the tutorials)."""
    tree = ast.parse((ROOT / "docs" / "conf.py").read_text())
    for node in tree.body:
        targets = [getattr(t, "id", None) for t in getattr(node, "targets", [])]
        if isinstance(node, ast.AnnAssign):
            targets = [getattr(node.target, "id", None)]
        if name in targets:
            return ast.literal_eval(node.value)
    raise KeyError(name)


@pytest.mark.skipif(not _has("numpydoc"), reason="numpydoc is not installed")
def test_public_api_docstrings_pass_the_validation_the_build_runs():
    """The build validates the public API's docstrings (a missing or unknown parameter, a missing
    Returns section fail -W); here without a build, and each name must exist: a misspelt name in
    the list would silently exempt its object."""
    from numpydoc.validate import validate

    checks = _conf_literal("numpydoc_validation_checks")
    names = _conf_literal("_VALIDATED")
    assert checks >= {"PR01", "PR02", "RT01"} and len(names) >= 15
    for name in names:
        errors = [e for e in validate(name)["errors"] if e[0] in checks]   # imports the object
        assert not errors, (name, errors)


@needs_docs
def test_gallery_scripts_have_no_empty_code_block_and_no_markdown_heading(tmp_path):
    """Sphinx-gallery reads each converted tutorial into the blocks it renders: no code block is
    empty once its hidden lines are removed (the first one used to be), the code cells keep their
    leading comments, and every heading is a reST title (a heading inside an included Markdown
    file is one MyST cannot nest: "Document headings start at H2")."""
    from sphinx_gallery.py_source_parser import remove_ignore_blocks, split_code_and_text_blocks

    hooks = _gallery_hooks()
    scripts = hooks.write_gallery_sources(tmp_path / "src")
    assert len(scripts) == len(list((ROOT / "tutorials").glob("[0-9][0-9]_*.py"))) == 7
    for script in scripts:
        _, blocks = split_code_and_text_blocks(str(script))
        code = [remove_ignore_blocks(b.content) for b in blocks if b.type == "code"]
        assert blocks[1].type == "code", script.name      # the docstring, then code
        assert all(c.strip() for c in code), script.name
        n_code_cells = sum(1 for kind, buf in hooks._cells(
            (ROOT / "tutorials" / script.name.removeprefix("tutorial_")).read_text().splitlines())
            if kind == "code" and "\n".join(buf).strip())
        assert len(code) == n_code_cells, script.name
    for md in (tmp_path / "src" / "md").glob("*.md"):
        assert not re.search(r"^#{1,6} ", md.read_text(), flags=re.M), md.name


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The site, built once with -W --keep-going: (completed process, html folder)."""
    if not DOCS_EXTRA:
        pytest.skip("the docs extra is not installed (pip install -e '.[docs]')")
    env = dict(os.environ, PFEM_TUTORIAL_QUICK="1", MPLBACKEND="Agg", PYVISTA_OFF_SCREEN="true",
               PYTHONPATH=os.pathsep.join([str(ROOT)] + sys.path))
    out = tmp_path_factory.mktemp("site") / "html"
    proc = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                           str(ROOT / "docs"), str(out)], env=env, capture_output=True, text=True,
                          timeout=900)
    return proc, out


class _Sections(HTMLParser):
    """Gallery figures (``<img class="sphx-glr-…-img">``) and ``<pre>`` blocks (code or its
    output) of a page, by the ``<h2>``/``<h3>`` heading they follow."""

    def __init__(self):
        super().__init__()
        self.section, self.figures, self.code, self.animations = None, {}, [], {}
        self._heading = self._pre = None
        self._python = False

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag in ("h2", "h3"):
            self._heading = ""
        elif tag == "img" and re.search(r"sphx-glr-(single|multi)-img", attrs.get("class") or ""):
            self.figures[self.section] = self.figures.get(self.section, 0) + 1
        elif tag == "img" and (attrs.get("id") or "").startswith("_anim_img"):
            self.animations[self.section] = self.animations.get(self.section, 0) + 1
        elif tag == "div" and "highlight-Python" in (attrs.get("class") or ""):
            self._python = True
        elif tag == "pre":
            self._pre = ""

    def handle_endtag(self, tag):
        if tag in ("h2", "h3") and self._heading is not None:
            self.section, self._heading = self._heading.rstrip("¶ \n"), None
        elif tag == "pre" and self._pre is not None:
            self.code.append((self.section, self._python, self._pre))
            self._pre, self._python = None, False

    def handle_data(self, data):
        if self._heading is not None:
            self._heading += data
        if self._pre is not None:
            self._pre += data


def _tutorial_page(out, k):
    parser = _Sections()
    parser.feed(next((out / "tutorials").glob(f"tutorial_{k}_*.html")).read_text())
    return parser


@pytest.mark.slow
def test_sphinx_site_builds_without_warnings(site):
    proc, out = site
    assert proc.returncode == 0, proc.stderr[-4000:]
    warnings = [ln for ln in proc.stderr.splitlines() if "WARNING" in ln or "ERROR" in ln]
    assert not warnings, "\n".join(warnings[:20])
    assert (out / "physics.html").is_file() and (out / "reference.html").is_file()
    assert (out / "api" / "pfem_skfem.cutting.saved.replot.html").is_file()


@pytest.mark.slow
@pytest.mark.parametrize("k", sorted(FIGURES_BY_SECTION))
def test_tutorial_figures_appear_in_the_section_that_draws_them(site, k):
    _, out = site
    page = _tutorial_page(out, k)
    assert page.figures == FIGURES_BY_SECTION[k]


@pytest.mark.slow
def test_the_site_shows_the_chip_forming(site):
    """Tutorial 06 plays the animation of its run (issue 30 item 3), in the section about it; no
    other page has one."""
    _, out = site
    for k in FIGURES_BY_SECTION:
        assert _tutorial_page(out, k).animations == ANIMATIONS_BY_SECTION.get(k, {}), k


@pytest.mark.slow
@pytest.mark.parametrize("k", sorted(FIGURES_BY_SECTION))
def test_tutorial_pages_have_no_empty_code_block(site, k):
    _, out = site
    page = _tutorial_page(out, k)
    assert any(python for _, python, _ in page.code)
    assert all(text.strip() for _, _, text in page.code), \
        [section for section, _, text in page.code if not text.strip()]
    # the code shown is the tutorial's code, so it keeps its width
    assert max(len(ln) for _, python, text in page.code if python
               for ln in text.splitlines()) <= 100
