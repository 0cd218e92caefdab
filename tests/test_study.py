"""The study runner (issue 13): a study file of cases on dask.distributed, resumable, with a table.

Each case is a very coarse cut of the demo scene over 0.012 mm (a few seconds), so the checks are
about the runner, not the physics: every case runs in its own folder, a failing case is recorded
with its named cause while the others complete, an interrupted case resumes to the result of an
uninterrupted run, and a study folder moved elsewhere resumes without running its done cases again.
"""

import shutil

import numpy as np
import pytest

pytest.importorskip("dask.distributed")

from pfem_skfem.cutting import CuttingRun, load_scene, run_scene  # noqa: E402
from pfem_skfem.cutting.cli.commands import main  # noqa: E402
from pfem_skfem.cutting.scene.loader import demo_scene_path  # noqa: E402
from pfem_skfem.cutting.study.case import case_state  # noqa: E402
from pfem_skfem.cutting.study.file import StudyError, load_study  # noqa: E402
from pfem_skfem.cutting.study.runner import open_study, run_study  # noqa: E402
from pfem_skfem.io import read_forces  # noqa: E402

TRAVEL = 0.012


def _scene_file(tmp_path):
    """The demo scene cut short, written where the study file can name it."""
    scene = load_scene(demo_scene_path()).replace(
        cut={"travel_mm": TRAVEL}, scene={"name": "tiny"},
        output={"plots": False, "checkpoint_every_mm": 0.004, "steady_window_mm": None, "frame_every_mm": 0.006})
    path = tmp_path / "scenes" / "tiny.toml"
    path.parent.mkdir()
    path.write_text(scene.to_toml())
    return path


def _study_file(tmp_path, body):
    _scene_file(tmp_path)
    path = tmp_path / "studies" / "tiny.toml"
    path.parent.mkdir(exist_ok=True)
    path.write_text('[study]\nname = "tiny"\n\n' + body)
    return path


GRID = """[[cases]]
scenes = ["../scenes/tiny.toml"]
schemes = ["explicit", "implicit"]
[cases.grid]
"cut.speed_m_s" = [10.0, 20.0]
"""

# Newton limited to one iteration and no step cut: the first step of the cut fails by name
FAILING = """
[[cases]]
scenes = ["../scenes/tiny.toml"]
schemes = ["implicit"]
[cases.set]
"implicit.max_iterations" = 1
"implicit.max_cuts" = 0
"implicit.tolerance" = 1e-12
"scene.name" = "hopeless"
"""


def test_study_of_four_cases_and_a_failing_one_on_a_local_cluster(tmp_path):
    study, folder = open_study(_study_file(tmp_path, GRID + FAILING), tmp_path / "out")
    assert [c.name for c in study.cases] == [
        "tiny_explicit_speed_m_s-10.0", "tiny_explicit_speed_m_s-20.0", "tiny_implicit_speed_m_s-10.0",
        "tiny_implicit_speed_m_s-20.0", "hopeless_implicit"]
    rows = run_study(study, folder, workers=2, progress=False)
    by = {r["case"]: r for r in rows}
    assert len(rows) == 5
    for name in study.cases[:4]:
        r = by[name.name]
        assert r["state"] == "done", r
        assert r["travel_mm"] == pytest.approx(TRAVEL, rel=1e-9)
        assert r["steps"] > 0 and r["cpu_s"] > 0 and r["particles_end"] > 0
        # the overrides reached the run: the case ran at its own speed
        assert r["speed_m_s"] == float(name.overrides["cut.speed_m_s"])
        # the code it ran with: this checkout's commit (or the package version outside git)
        from pfem_skfem.cutting.study.case import code_revision
        assert r["revision"] == code_revision()
    assert by["tiny_implicit_speed_m_s-10.0"]["steps"] == round(2500 * TRAVEL)
    bad = by["hopeless_implicit"]
    assert bad["state"] == "failed" and "Newton" in bad["cause"]
    table = (folder / "results.md").read_text()
    assert "hopeless_implicit" in table and "Failed cases:" in table
    assert (folder / "results.csv").read_text().count("\n") == 6


def test_an_interrupted_case_resumes_to_the_same_result_in_a_moved_folder(tmp_path):
    from dask.distributed import LocalCluster

    study, folder = open_study(_study_file(tmp_path, GRID), tmp_path / "first")
    case = study.case("tiny_implicit_speed_m_s-10.0")
    # a run killed after its first checkpoint: it stops mid-cut, the checkpoint stays on disk
    run = CuttingRun(case.scene, folder / "cases" / case.name / "run", scheme=case.scheme, progress=False)
    run._frame()
    while run.travel < 0.006 - 1e-12:
        run.step()
    del run
    assert case_state(folder / "cases" / case.name) == "partial"
    moved = tmp_path / "elsewhere" / "study"
    moved.parent.mkdir()
    shutil.move(str(folder), str(moved))
    # a cluster started apart, used through its address
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        again, where = open_study(moved)
        rows = run_study(again, where, scheduler=cluster.scheduler_address, progress=False)
    assert where == moved and all(r["state"] == "done" for r in rows)
    straight = run_scene(case.scene, tmp_path / "straight", scheme=case.scheme, progress=False)
    resumed = read_forces(moved / "cases" / case.name / "run" / "forces.csv")
    ref = read_forces(tmp_path / "straight" / "forces.csv")
    np.testing.assert_allclose(resumed["Fc_N_per_mm"], ref["Fc_N_per_mm"], rtol=1e-9, atol=1e-9)
    assert rows[2]["steps"] == straight["steps"]
    # a second start finds every case done and runs nothing
    mtime = (moved / "cases" / case.name / "run" / "summary.json").stat().st_mtime_ns
    assert main(["study", str(moved), "--no-progress"]) == 0
    assert (moved / "cases" / case.name / "run" / "summary.json").stat().st_mtime_ns == mtime


def test_dry_run_lists_the_cases_and_runs_nothing(tmp_path, capsys):
    path = _study_file(tmp_path, GRID)
    assert main(["study", str(path), "--out", str(tmp_path / "dry"), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert out.count("pending") == 4 and "4 cases" in out
    assert not any((tmp_path / "dry" / "cases").glob("*/run"))


@pytest.mark.parametrize("body, message", [
    ('[[cases]]\nscenes = ["../scenes/tiny.toml"]\nschemes = ["leapfrog"]\n', "schemes must be"),
    ('[[cases]]\nscenes = ["../scenes/none.toml"]\n', "none.toml"),
    ('[[cases]]\nscenes = ["../scenes/tiny.toml"]\n[cases.set]\n"cut.speed_m_s" = -1.0\n', "speed_m_s"),
    ('[[cases]]\nscenes = ["../scenes/tiny.toml"]\n[cases.set]\n"nosuch.key" = 1\n', "section.key"),
    ('[[cases]]\nscenes = ["../scenes/tiny.toml", "../scenes/tiny.toml"]\n', "share a folder"),
])
def test_bad_study_files_are_refused_before_any_case_runs(tmp_path, body, message):
    with pytest.raises(StudyError, match=message):
        load_study(_study_file(tmp_path, body))


def test_the_shipped_paper_studies_hold_the_papers_34_runs_and_table3_and_locking():
    from pathlib import Path

    here = Path(__file__).resolve().parents[1] / "validation" / "studies"
    n = {p.stem: len(load_study(p).cases) for p in here.glob("paper_*.toml")}
    assert n == {"paper_table4": 18, "paper_table5": 16, "paper_table3": 4, "paper_locking": 4}
    t5 = load_study(here / "paper_table5.toml")
    assert {c.scene.cut.travel_mm for c in t5.cases} == {0.5}
    assert {c.scene.implicit.steps_per_mm * 0.5 for c in t5.cases if c.scheme == "implicit"} == {1250}


def test_only_selects_cases_by_name_and_refuses_a_pattern_that_matches_none(tmp_path, capsys):
    from pfem_skfem.cutting.study.runner import select_cases

    path = _study_file(tmp_path, GRID)
    study = load_study(path)
    chosen = select_cases(study, ["*_explicit_*", "tiny_implicit_speed_m_s-20.0"])
    assert [c.name for c in chosen.cases] == ["tiny_explicit_speed_m_s-10.0", "tiny_explicit_speed_m_s-20.0",
                                              "tiny_implicit_speed_m_s-20.0"]
    assert select_cases(study, None) is study
    with pytest.raises(StudyError, match=r"--only 'tiny_leapfrog\*' matches no case.*tiny_explicit_speed_m_s-10.0"):
        select_cases(study, ["tiny_leapfrog*"])
    assert main(["study", str(path), "--out", str(tmp_path / "dry"), "--dry-run", "--only", "*_implicit_*"]) == 0
    assert "2 cases" in capsys.readouterr().out


def test_done_rows_of_an_earlier_table_are_adopted_and_the_rest_runs(tmp_path):
    """A study moved to a new machine keeps only its committed results table: --adopt takes its
    done rows as done cases (byte-identical in the new table), and leaves to run the cases whose
    row failed, whose overrides differ, or that the table does not hold."""
    from pfem_skfem.cutting.study.runner import adopt_rows
    from pfem_skfem.cutting.study.table import COLUMNS, collect, write_tables

    path = _study_file(tmp_path, GRID)
    study, first = open_study(path, tmp_path / "first")
    rows = []
    for case in study.cases:
        row = {k: None for k in COLUMNS}
        row.update(case=case.name, scheme=case.scheme, state="done", steps=123, wall_s=4.5, cpu_s=4.25,
                   Fc_N_per_mm=187.25, Ff_N_per_mm=55.125, cause=None,
                   overrides=" ".join(f"{k}={v}" for k, v in case.overrides.items()))
        rows.append(row)
    rows[1].update(state="failed", cause="numerical failure: inverted element")
    rows[2]["overrides"] = "cut.speed_m_s=99.0"
    rows[3]["case"] = "not_in_this_study"
    table = tmp_path / "published.csv"
    write_tables(tmp_path, rows)
    (tmp_path / "results.csv").rename(table)

    study, again = open_study(path, tmp_path / "second")
    adopted, skipped = adopt_rows(study, again, table)
    assert adopted == ["tiny_explicit_speed_m_s-10.0"]
    assert len(skipped) == 3 and any("failed" in why for why in skipped)
    assert any("overrides differ" in why for why in skipped) and any("not a case" in why for why in skipped)
    states = {c.name: case_state(again / "cases" / c.name) for c in study.cases}
    assert states == {"tiny_explicit_speed_m_s-10.0": "done", "tiny_explicit_speed_m_s-20.0": "pending",
                      "tiny_implicit_speed_m_s-10.0": "pending", "tiny_implicit_speed_m_s-20.0": "pending"}
    got = {r["case"]: r for r in collect(again)}["tiny_explicit_speed_m_s-10.0"]
    assert got["Fc_N_per_mm"] == 187.25 and got["steps"] == 123 and got["adopted_from"] == str(table)
    write_tables(again, collect(again))
    line = [ln for ln in (again / "results.csv").read_text().splitlines() if ln.startswith("tiny_explicit_speed_m_s-10.0,")]
    assert line == [ln for ln in table.read_text().splitlines() if ln.startswith("tiny_explicit_speed_m_s-10.0,")]
    assert "Adopted from" in (again / "results.md").read_text()
    # adopting twice changes nothing; a table that is not one is refused by name
    assert adopt_rows(study, again, table)[0] == []
    with pytest.raises(StudyError, match="no such results table"):
        adopt_rows(study, again, tmp_path / "none.csv")


ONE = """[[cases]]
scenes = ["../scenes/tiny.toml"]
schemes = ["implicit"]
[cases.set]
"cut.travel_mm" = {travel}
"""


def test_an_edited_study_file_refuses_its_stale_cases_unless_rerun_changed(tmp_path, capsys):
    """The issue's case: travel 0.006 → 0.008 mm in the study file, same --out. The old result is
    refused by name (and study.toml is not rewritten) until --rerun-changed runs the case anew."""
    path = _study_file(tmp_path, ONE.format(travel=0.006))
    out = tmp_path / "out"
    assert main(["study", str(path), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    (case,) = (out / "cases").iterdir()
    first = (out / "study.toml").read_text()
    import json
    sha = json.loads((case / "case.json").read_text())["scene_sha256"]
    assert len(sha) == 64

    path.write_text(path.read_text().replace("0.006", "0.008"))
    capsys.readouterr()
    assert main(["study", str(path), "--out", str(out), "--workers", "1", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert f"{case.name}: [cut] travel_mm 0.006 → 0.008" in err and "--rerun-changed" in err
    assert (out / "study.toml").read_text() == first           # still the study of the results
    assert read_forces(case / "run" / "forces.csv")["travel_mm"][-1] == pytest.approx(0.006)

    assert main(["study", str(path), "--out", str(out), "--workers", "1", "--no-progress",
                 "--rerun-changed"]) == 0
    assert read_forces(case / "run" / "forces.csv")["travel_mm"][-1] == pytest.approx(0.008)
    assert "0.008" in (out / "study.toml").read_text()
    assert json.loads((case / "case.json").read_text())["scene_sha256"] != sha
    # unchanged now: the same file again is accepted and runs nothing
    assert main(["study", str(path), "--out", str(out), "--workers", "1", "--no-progress"]) == 0


def test_a_key_the_schema_gained_later_is_no_change_of_a_case(tmp_path):
    """A case folder written before a key existed (its scene.toml lacks it) is the same case
    while the study file leaves the key at its default."""
    from pfem_skfem.cutting.study.case import case_change

    path = _study_file(tmp_path, ONE.format(travel=0.006))
    study, folder = open_study(path, tmp_path / "out")
    case = study.cases[0]
    scene_toml = folder / "cases" / case.name / "scene.toml"
    text = scene_toml.read_text()
    lines = [ln for ln in text.splitlines() if not ln.startswith("conform_dip_hmin")]
    assert len(lines) == len(text.splitlines()) - 1
    scene_toml.write_text("\n".join(lines) + "\n")
    assert case_change(folder / "cases" / case.name, case.scene, case.scheme) is None
    assert "scheme implicit → explicit" in case_change(folder / "cases" / case.name, case.scene, "explicit")


@pytest.mark.parametrize("content", ["", "{not json", "[1, 2]", '{"name": "x"}'])
def test_a_corrupt_case_record_is_an_error_naming_the_case(tmp_path, content, capsys):
    path = _study_file(tmp_path, ONE.format(travel=0.006))
    study, folder = open_study(path, tmp_path / "out")
    name = study.cases[0].name
    (folder / "cases" / name / "case.json").write_text(content)
    for source in (path, folder):              # the study file, and the study folder itself
        with pytest.raises(StudyError, match=rf"case '{name}': .*case\.json is unreadable"):
            open_study(source, tmp_path / "out")
    assert main(["study", str(folder), "--no-progress"]) == 2
    assert f"case '{name}'" in capsys.readouterr().err


def test_study_inputs_and_faults_are_one_line_with_their_exit_code(tmp_path, capsys):
    """A binary study file (2), an --out that cannot be made (3), a scheduler that cannot be
    reached (3, after the 10 s connect timeout): one named line each, no traceback; and --dry-run
    writes nothing."""
    path = _study_file(tmp_path, ONE.format(travel=0.006))
    binary = tmp_path / "studies" / "binary.toml"
    binary.write_bytes(bytes(range(128, 256)) * 3)
    cases = [(["study", str(binary)], 2, "is not UTF-8 text"),
             (["study", str(path), "--out", "/proc/pfem_skfem_test/study"], 3, "I/O error"),
             (["study", str(path), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:1"], 3,
              "cannot reach the dask scheduler at 'tcp://127.0.0.1:1'")]
    for argv, code, fragment in cases:
        assert main(argv + ["--no-progress"]) == code, argv
        err = capsys.readouterr().err
        assert fragment in err and "Traceback" not in err, err
    assert main(["study", str(path), "--out", str(tmp_path / "dry"), "--dry-run"]) == 0
    assert not (tmp_path / "dry").exists()


def test_ctrl_c_stops_the_study_and_every_case_resumes(tmp_path):
    """SIGINT to `pfem-skfem study`: exit 130 with one line, the workers stopped, and the study
    started again finishes the case from its checkpoint."""
    import os
    import signal
    import subprocess
    import sys
    import time

    path = _study_file(tmp_path, ONE.format(travel=0.12))
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "pfem_skfem", "study", str(path), "--out", str(out),
                             "--workers", "1", "--no-progress"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=dict(os.environ, OPENBLAS_NUM_THREADS="1"))
    try:
        deadline = time.monotonic() + 120
        forces = None
        while time.monotonic() < deadline and proc.poll() is None:
            found = list(out.glob("cases/*/run/forces.csv"))
            if found and len(found[0].read_text().splitlines()) > 3:
                forces = found[0]
                break
            time.sleep(0.1)
        assert forces is not None and proc.poll() is None, "the case ended before the interrupt"
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    case = forces.parent.parent
    assert case_state(case) == "partial"          # stopped mid-case, its checkpoint kept
    assert main(["study", str(path), "--out", str(out), "--workers", "1", "--no-progress"]) == 0
    assert case_state(case) == "done"
    assert read_forces(forces)["travel_mm"][-1] == pytest.approx(0.12)


@pytest.mark.parametrize("content", [b"[cut\n", bytes(range(128, 256))], ids=["garbage", "binary"])
def test_a_case_whose_scene_is_unreadable_is_an_error_naming_the_case(tmp_path, content, capsys):
    path = _study_file(tmp_path, ONE.format(travel=0.006))
    study, folder = open_study(path, tmp_path / "out")
    name = study.cases[0].name
    (folder / "cases" / name / "scene.toml").write_bytes(content)
    for source in (path, folder):
        assert main(["study", str(source), "--out", str(folder), "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert f"case '{name}': its scene.toml is unreadable" in err and "Traceback" not in err
