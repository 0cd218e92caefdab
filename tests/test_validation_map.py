"""validation/README.md is the map of validation/: it cannot go stale.

Every script of ``validation/`` (its groups and the shared helpers) has a row, every path and test
the map names exists, and every page of ``validation/results/`` is named after the script that
writes it (the script's name, or its name as a prefix).
"""

import re

from conftest import ROOT, VALIDATION, validation_scripts

MAP = (VALIDATION / "README.md").read_text()


def _rows():
    """{script path relative to validation/: its table row} of the map's 'Every script' table."""
    table = MAP.split("## Every script", 1)[1]
    rows = {}
    for line in table.splitlines():
        m = re.match(r"\| [a-z]+ \| \[`[a-z_]+\.py`\]\(([a-z_/]+\.py)\) \|", line)
        if m:
            rows[m.group(1)] = line
    return rows


def test_every_script_has_a_row_and_every_row_a_script():
    scripts = {p.relative_to(VALIDATION).as_posix() for p in validation_scripts().values()}
    assert scripts == set(_rows())


def test_the_row_names_the_group_of_the_folder_and_the_command_runs_the_script():
    for rel, row in _rows().items():
        group = row.split("|")[1].strip()
        folder = rel.split("/")[0] if "/" in rel else "helpers"
        assert group == folder, row
        command = row.split("|")[4]
        if "python validation/" in command:
            assert f"python validation/{rel}" in command, row


def test_every_test_and_page_the_map_names_exists():
    for name in set(re.findall(r"`(tests/test_[a-z_]+\.py)(?:::([a-z_0-9]+))?`", MAP)):
        path, func = ROOT / name[0], name[1]
        assert path.is_file(), name
        if func:
            assert f"def {func}(" in path.read_text(), name
    for rel, row in _rows().items():
        pages = row.split("|")[5]
        for page in re.findall(r"`([a-z_]+\.(?:md|csv|png))`", pages):
            assert (VALIDATION / "results" / page).is_file(), (rel, page)


def test_every_results_page_is_named_after_its_script():
    stems = set(validation_scripts())
    for path in sorted((VALIDATION / "results").glob("*.*")):
        assert any(path.stem == s or path.stem.startswith(s + "_") for s in stems), path.name
