"""The tutorials as a sphinx-gallery: the converter and the hook ``docs/conf.py`` names.

The tutorials (``tutorials/*.py``) are jupytext py:percent scripts with Markdown cells. Sphinx-gallery
wants reST text blocks, so :func:`convert_tutorial` writes a gallery script per tutorial: each
Markdown heading becomes a reST section title in the gallery script (so the page's sections nest as
the tutorial's headings do), and the Markdown between headings goes to a file that the text block
includes through MyST (so math, links and tables stay Markdown).

The hook lives in this module, not in ``conf.py``, because Sphinx pickles its configuration with
the environment and cannot pickle a function: ``sphinx_gallery_conf`` names it by its fully
qualified name (``"_gallery_hooks.reset_tutorial"``), which sphinx-gallery imports.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
SRC = DOCS / "_tutorials_src"
# one reST underline per Markdown heading level below the page title ("=", written by the docstring)
_UNDERLINE = {2: "-", 3: "~", 4: "^"}
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def _cells(lines):
    """Split a py:percent script into ("md" | "code", lines) cells, the jupytext header dropped."""
    cells, kind, buf = [], None, []
    for line in lines:
        m = re.match(r"^# %%(.*)$", line)
        if m:
            if kind is not None:
                cells.append((kind, buf))
            kind, buf = ("md" if "[markdown]" in m.group(1) else "code"), []
            continue
        if kind is None:  # the jupytext header, before the first cell
            continue
        buf.append(line)
    if kind is not None:
        cells.append((kind, buf))
    return cells


def _uncomment(buf):
    return [re.sub(r"^# ?", "", ln) for ln in buf]


def _rst_title(text: str, level: int) -> str:
    """A Markdown heading's text as a reST section title (inline code kept as a literal)."""
    text = re.sub(r"(?<!`)`([^`]+)`(?!`)", r"``\1``", text)
    if level not in _UNDERLINE:
        raise ValueError(f"heading level {level} of {text!r}: the tutorials use levels 2 to 4")
    return f"{text}\n{_UNDERLINE[level] * len(text)}\n"


def _md_pieces(lines):
    """Split Markdown lines at their headings: a list of ("title", level, text) and ("md", text)."""
    pieces, buf, fence = [], [], False
    for line in lines:
        if line.lstrip().startswith(("```", "~~~")):
            fence = not fence
        m = None if fence else _HEADING.match(line)
        if m:
            if "".join(buf).strip():
                pieces.append(("md", "\n".join(buf).strip() + "\n"))
            pieces.append(("title", len(m.group(1)), m.group(2)))
            buf = []
        else:
            buf.append(line)
    if "".join(buf).strip():
        pieces.append(("md", "\n".join(buf).strip() + "\n"))
    return pieces


def _include_path(md: Path) -> str:
    """The path an include directive names: from the Sphinx source folder (``/…``) when the file
    is in it, else absolute (a conversion outside ``docs/``, as a test makes, is not built)."""
    try:
        return "/" + md.relative_to(DOCS).as_posix()
    except ValueError:
        return md.as_posix()


def convert_tutorial(path: Path, md_dir: Path) -> str:
    """The sphinx-gallery script of a py:percent tutorial.

    Parameters
    ----------
    path : Path
        The tutorial, ``tutorials/NN_name.py``; its first cell is Markdown and starts with the
        page title (``# Title``).
    md_dir : Path
        Folder (under ``docs/``) for the Markdown files that the text blocks include.

    Returns
    -------
    str
        The gallery script: a docstring with the title and the first cell, then one text block per
        Markdown cell and one code block per non-empty code cell, in the tutorial's order.

    Raises
    ------
    ValueError
        If the tutorial does not open with a Markdown cell whose first line is a level-1 heading.
    """
    cells = _cells(path.read_text().splitlines())
    if not cells or cells[0][0] != "md":
        raise ValueError(f"{path}: a tutorial opens with a Markdown cell holding its title")
    first = _uncomment(cells[0][1])
    while first and not first[0].strip():
        first.pop(0)
    m = _HEADING.match(first[0]) if first else None
    if not m or len(m.group(1)) != 1:
        raise ValueError(f"{path}: the first Markdown cell starts with the title, '# Title'")
    title = m.group(2)
    n = 0

    def rst(lines):
        """reST of Markdown lines: titles as reST, the text between them included through MyST."""
        nonlocal n
        out = []
        for piece in _md_pieces(lines):
            if piece[0] == "title":
                out.append(_rst_title(piece[2], piece[1]))
                continue
            n += 1
            md = md_dir / f"{path.stem}_{n:02d}.md"
            md.write_text(piece[1])
            out.append(f".. include:: {_include_path(md)}\n"
                       f"   :parser: myst_parser.sphinx_\n")
        return "\n".join(out)

    blocks = [f'"""\n{title}\n{"=" * len(title)}\n\n{rst(first[1:])}"""\n']
    # the tutorial's own path, executed but not shown, at the top of its first code cell: a
    # tutorial may find files beside it (../validation). Inside that cell rather than a cell of its
    # own, which would be shown as an empty code block.
    hidden = ("# sphinx_gallery_start_ignore\n"
              f"__file__ = {str(path)!r}\n"
              "# sphinx_gallery_end_ignore\n")
    for kind, buf in cells[1:]:
        if kind == "code":
            code = "\n".join(buf).strip("\n")
            if code:
                # the blank line after "# %%" keeps a leading comment in the code: without it,
                # sphinx-gallery would read the comment lines as a text block
                blocks.append("# %%\n\n" + hidden + code + "\n")
                hidden = ""
            continue
        text = rst(_uncomment(buf))
        if text.strip():
            blocks.append("# %%\n" + "".join(f"# {ln}".rstrip() + "\n" for ln in text.splitlines()))
    if hidden:
        raise ValueError(f"{path}: a tutorial has at least one code cell")
    return "\n".join(blocks)


def write_gallery_sources(src: Path = SRC) -> list[Path]:
    """Convert every ``tutorials/NN_*.py`` into ``src`` (emptied first); return the scripts."""
    if src.exists():
        shutil.rmtree(src)
    (src / "md").mkdir(parents=True)
    (src / "README.rst").write_text(
        "Tutorials\n=========\n\nTeaching scripts, smallest concept first, run here on their quick "
        "settings (``PFEM_TUTORIAL_QUICK=1``). Each is a plain Python script in ``tutorials/``: run "
        "it with ``python tutorials/<name>.py`` for the full settings.\n")
    scripts = []
    for path in sorted((ROOT / "tutorials").glob("[0-9][0-9]_*.py")):
        script = src / f"tutorial_{path.name}"
        script.write_text(convert_tutorial(path, src / "md"))
        scripts.append(script)
    return scripts


_OUT = Path(tempfile.mkdtemp(prefix="pfem_docs_"))


def reset_tutorial(gallery_conf, fname, when=None):
    """Before each tutorial: its own output folder, named by ``PFEM_TUTORIAL_OUT`` and made the
    working directory (tutorials that write to the working directory write there)."""
    out = _OUT / Path(fname).stem
    out.mkdir(parents=True, exist_ok=True)
    os.environ["PFEM_TUTORIAL_OUT"] = str(out)
    os.chdir(out)
