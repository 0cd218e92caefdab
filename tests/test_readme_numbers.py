"""The README's status numbers are the results tables' (issue 17 item 5): no hand-copied figures.

``validation/readme_status.py`` writes the block between the status markers of README.md from the
CSVs of validation/results/; the README must hold exactly what it would write now.
"""

from pathlib import Path

from conftest import validation_script

ROOT = Path(__file__).resolve().parents[1]


def _module():
    return validation_script("readme_status")


def test_readme_status_block_is_the_one_the_results_tables_give():
    mod = _module()
    block = mod.status_block()
    readme = (ROOT / "README.md").read_text()
    assert block in readme, "README.md is out of date: run python validation/readme_status.py"
    assert readme.count(mod.END) == 1


def test_the_block_reads_its_numbers_from_the_tables(tmp_path, monkeypatch):
    """A changed table changes the block (the check has teeth)."""
    mod = _module()
    for name in ("paper_comparison.csv", "reduced_cut.csv", "scheme_agreement.csv", "locking.csv",
                 "nodal_pressure_cut.csv", "contact_convergence_steps.csv", "contact_convergence_kappa.csv"):
        (tmp_path / name).write_text((mod.RESULTS / name).read_text())
    text = (tmp_path / "reduced_cut.csv").read_text().splitlines()
    head, rows = text[0], text[1:]
    cols = head.split(",")
    i = cols.index("Fc_N_per_mm")
    rows = [",".join(v if k != i else "123.456" for k, v in enumerate(r.split(","))) for r in rows]
    (tmp_path / "reduced_cut.csv").write_text("\n".join([head] + rows) + "\n")
    before = mod.status_block()
    monkeypatch.setattr(mod, "RESULTS", tmp_path)
    after = mod.status_block()
    assert before != after and "123.5 / 123.5 N/mm" in after


def test_published_tables_name_forces_per_mm():
    """Forces are per mm of thickness and the published tables' columns say so (issue 12); a study
    table made before the rename is copied under the new names (validation/common.py)."""
    for path in sorted((ROOT / "validation" / "results").rglob("*.csv")):
        head = path.read_text().split("\n", 1)[0].strip().split(",")
        assert not [c for c in head if c.endswith("_N")], path
    assert validation_script("common").renamed_csv(b"case,Fc_N,Ff_N\r\na,1.5,2\r\n") == b"case,Fc_N_per_mm,Ff_N_per_mm\r\na,1.5,2\r\n"
