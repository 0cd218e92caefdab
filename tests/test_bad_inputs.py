"""Every bad input of the command line in one table: its exit code and the words of its one-line
message (issue 12). Each case runs ``pfem_skfem.cutting.cli.commands.main`` in-process and is refused before
any step is taken, so the table runs in seconds."""

import numpy as np
import pytest

from pfem_skfem.cutting import demo_scene_path, load_scene
from pfem_skfem.cutting.cli import commands as cli
from pfem_skfem.cutting.scene import SceneError, toml_text

DEMO = load_scene(demo_scene_path())


def scene_file(tmp_path, name="s.toml", **changes):
    """The demo scene with ``changes`` = {section: {key: value}} written unvalidated to a file."""
    data = DEMO.to_dict()
    for section, keys in changes.items():
        data[section].update(keys)
    path = tmp_path / name
    path.write_text(toml_text(data))
    return str(path)


def run_folder(tmp_path, checkpoint_bytes):
    """A run folder with the demo's scene.toml and a damaged checkpoint.npz."""
    d = tmp_path / "run"
    d.mkdir()
    (d / "scene.toml").write_text(DEMO.to_toml())
    if checkpoint_bytes is not None:
        (d / "checkpoint.npz").write_bytes(checkpoint_bytes)
    return str(d)


def truncated_checkpoint():
    import io
    buf = io.BytesIO()
    np.savez(buf, meta=np.array("{}"), triangles=np.zeros((50, 3), dtype=np.int64))
    return buf.getvalue()[:200]


def file_at(tmp_path):
    (tmp_path / "afile").write_text("x")
    return str(tmp_path / "afile")


def fifo_at(tmp_path):
    import os
    os.mkfifo(tmp_path / "pipe.toml")
    return str(tmp_path / "pipe.toml")


def binary_file(tmp_path):
    path = tmp_path / "bin.toml"
    path.write_bytes(bytes(range(128, 256)) * 4)
    return str(path)


def text_file(tmp_path, text):
    path = tmp_path / "text.toml"
    path.write_text(text)
    return str(path)


def nul_file(tmp_path):
    path = tmp_path / "nul.toml"
    path.write_bytes(b"\x00" * 64)
    return str(path)


S = scene_file
CASES = [
    # (id, argv(tmp_path), exit code, fragment of the message)
    ("unsafe-name", lambda t: ["check", S(t, scene={"name": "../../x"})], 2, "[scene] name = '../../x' is not allowed"),
    ("empty-out", lambda t: ["run", "--out", ""], 2, "--out must name a folder"),
    ("out-is-file", lambda t: ["run", "--out", file_at(t)], 3, "is a file, not a folder"),
    ("out-under-file", lambda t: ["run", "--out", file_at(t) + "/sub/dir"], 3, "which is a file, not a folder"),
    ("out-in-proc", lambda t: ["run", "--out", "/proc/pfem_skfem_test/out"], 3, "/proc/pfem_skfem_test/out"),  # root: mkdir fails; a user: not writable
    ("never-touches", lambda t: ["check", S(t, cut={"start_gap_mm": 0.1})], 2, "ends before the tool touches the workpiece"),
    ("molten", lambda t: ["check", S(t, workpiece={"temperature_K": 1700.0})], 2, "[workpiece] temperature_K = 1700.0 must be below [material] T_melt_K = 1648.0"),
    ("no-strength", lambda t: ["check", S(t, material={"A_MPa": 0.0, "B_MPa": 0.0})], 2, "A_MPa = B_MPa = 0"),
    ("at-floor", lambda t: ["run", S(t, workpiece={"temperature_K": 1647.99})], 2, "no strength at the start temperature"),
    ("window-past-end", lambda t: ["check", S(t, output={"steady_window_mm": [0.05, 0.2]})], 2, "[output] steady_window_mm = [0.05, 0.2] must lie within [0, travel_mm] = [0, 0.1]"),
    ("window-no-sample", lambda t: ["check", S(t, output={"steady_window_mm": [0.05, 0.0501]})], 2, "would hold no force sample"),
    ("force-cadence", lambda t: ["check", S(t, output={"force_every_mm": 0.2})], 2, "[output] force_every_mm = 0.2 is longer than the travel [cut] travel_mm = 0.1"),
    ("remesh-cadence", lambda t: ["check", S(t, remesh={"every_mm": 0.2})], 2, "[remesh] every_mm = 0.2 is longer than the travel"),
    ("newton-tol", lambda t: ["check", S(t, implicit={"tolerance": 0.5})], 2, "[implicit] tolerance = 0.5 is out of range: must be a number > 0 and <= 0.01"),
    ("friction", lambda t: ["check", S(t, tool={"friction": 5.0})], 2, "[tool] friction = 5.0 is out of range: must be a number >= 0 and <= 1"),
    ("speed", lambda t: ["check", S(t, cut={"speed_m_s": 1000.0})], 2, "[cut] speed_m_s = 1000.0 is out of range: must be a number > 0 and <= 300"),
    ("too-long", lambda t: ["run", "--scheme", "explicit", "--max-hours", "1e-6", "--out", str(t / "o")], 2, "above --max-hours 1e-06: use --scheme implicit"),
    ("max-hours", lambda t: ["run", "--max-hours", "0"], 2, "--max-hours must be > 0"),
    ("cloud-coarser-than-depth", lambda t: ["run", S(t, workpiece={"length_mm": 2.0, "height_mm": 0.5},
                                                     mesh={"spacing_fine_mm": 5.0, "spacing_coarse_mm": 5.0})], 2,
     "[mesh] spacing_fine_mm = 5 leaves 0.02 particle spacings across [cut] depth_mm = 0.1: must be <= 0.1"),
    ("implicit-step-too-long", lambda t: ["run", S(t, implicit={"steps_per_mm": 1e-6})], 2,
     "[implicit] steps_per_mm = 1e-06 moves the tool 1e+08 h_min per step: must be >= 50"),
    ("implicit-step-by-option", lambda t: ["check", S(t, scheme={"name": "explicit"}, implicit={"steps_per_mm": 10.0}),
                                           "--scheme", "implicit"], 2, "moves the tool 10 h_min per step"),
    ("near-zero-kelvin", lambda t: ["check", S(t, workpiece={"temperature_K": 1e-9})], 2,
     "[workpiece] temperature_K = 1e-09 is out of range: must be a number >= 4"),
    ("too-long-implicit", lambda t: ["run", S(t, implicit={"steps_per_mm": 1e12}), "--out", str(t / "o")], 2,
     "the implicit run is estimated at"),
    ("huge-check", lambda t: ["check", S(t, workpiece={"length_mm": 1e6})], 4, "GB are available"),
    ("huge-run", lambda t: ["run", S(t, workpiece={"length_mm": 1e6}), "--out", str(t / "o")], 4, "make [workpiece] length_mm/height_mm or [cut] travel_mm smaller"),
    ("binary-scene", lambda t: ["check", binary_file(t)], 2, "is not UTF-8 text (byte 0x80 at offset 0)"),
    ("nul-scene", lambda t: ["run", nul_file(t)], 2, "holds NUL bytes"),
    ("toml-syntax", lambda t: ["check", text_file(t, "[cut\n")], 2, "scene is not valid TOML"),
    ("dir-scene", lambda t: ["check", str(t)], 2, "is a directory, not a TOML file"),
    ("missing-scene", lambda t: ["run", str(t / "nope.toml")], 2, "scene file not found"),
    ("dev-null-scene", lambda t: ["check", "/dev/null"], 2, "/dev/null is not a regular file (a device, pipe or socket)"),
    ("fifo-scene", lambda t: ["run", fifo_at(t)], 2, "is not a regular file (a device, pipe or socket)"),
    ("room-above-melt", lambda t: ["check", S(t, material={"T_room_K": 2000.0})], 2,
     "[material] T_room_K = 2000.0 must be below T_melt_K = 1648.0 (the AISI_4340 preset's)"),
    ("resume-a-file", lambda t: ["resume", file_at(t)], 2, "is a file, not a run folder"),
    ("resume-no-dir", lambda t: ["resume", str(t / "nope")], 2, "run folder not found"),
    ("resume-no-checkpoint", lambda t: ["resume", run_folder(t, None)], 2, "no checkpoint in"),
    ("resume-empty", lambda t: ["resume", run_folder(t, b"")], 3, "is unreadable"),
    ("resume-truncated", lambda t: ["resume", run_folder(t, truncated_checkpoint())], 3, "truncated, empty or not a checkpoint"),
    ("resume-garbage", lambda t: ["resume", run_folder(t, b"PK\x03\x04" + bytes(range(256)))], 3, "is unreadable"),
    ("plot-no-dir", lambda t: ["plot", str(t / "nope")], 2, "run folder not found"),
    ("bad-option", lambda t: ["run", "--speed", "3"], 2, "unrecognized arguments: --speed"),
    ("bad-scheme", lambda t: ["check", "x.toml", "--scheme", "rk4"], 2, "invalid choice: 'rk4'"),
]


@pytest.mark.parametrize("argv, code, fragment", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_named_line(tmp_path, capsys, monkeypatch, argv, code, fragment):
    monkeypatch.chdir(tmp_path)       # a default runs/ folder would land here, never in the repo
    assert cli.main(argv(tmp_path)) == code
    err = capsys.readouterr().err
    assert fragment in err
    assert "Traceback" not in err
    assert not (tmp_path / "runs").exists() and not (tmp_path / "o").exists()  # refused before any work


@pytest.mark.parametrize("exc, code, fragment", [
    (ValueError("pressure 8.6e+18 MPa is beyond the range"), 1, "run failed: unexpected ValueError: pressure"),
    (MemoryError(), 4, "out of memory during the run"),
    (PermissionError(13, "Permission denied"), 3, "I/O error during the run"),
    (KeyboardInterrupt(), 130, "interrupted; continue with `pfem-skfem resume"),
])
def test_failure_after_the_start_is_one_named_line(tmp_path, capsys, monkeypatch, exc, code, fragment):
    """An exception after the start is the run's: never exit 2 ("invalid input"), never a traceback."""

    def boom(*args, **kwargs):
        raise exc

    monkeypatch.setattr("pfem_skfem.cutting.run.run_scene", boom)
    assert cli.main(["run", "--out", str(tmp_path / "o")]) == code
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err


def test_run_failure_is_exit_1(tmp_path, capsys, monkeypatch):
    from pfem_skfem.cutting import run

    def boom(*args, **kwargs):
        raise run.RunFailure("NaN in the displacement at step 36")

    monkeypatch.setattr("pfem_skfem.cutting.run.run_scene", boom)
    assert cli.main(["run", "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "run failed: NaN in the displacement at step 36" in err and "failure.vtu" in err


def test_conventions(capsys):
    """A bare command prints help (with the exit codes), --version, and help carries no reST."""
    assert cli.main([]) == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: pfem-skfem") and "exit codes:" in out
    for code, text in cli.EXIT_CODES.items():
        assert f"{code:<4} {text}" in out
    assert "``" not in out and ":mod:" not in out and ":func:" not in out
    assert cli.main(["--version"]) == 0
    from pfem_skfem import __version__
    assert capsys.readouterr().out.strip() == f"pfem-skfem {__version__}"
    # every command the parser has is listed in the top-level help, and says its exit codes
    import argparse
    parser = cli._parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert set(subs) == {"run", "check", "resume", "plot", "animate", "plan", "study", "verify"}
    for sub in subs:
        assert f"pfem-skfem {sub} " in out, sub
        assert cli.main([sub, "--help"]) == 0
        text = capsys.readouterr().out
        assert "``" not in text and "exit codes:" in text, sub


def test_python_dash_m(tmp_path):
    import subprocess
    import sys
    res = subprocess.run([sys.executable, "-m", "pfem_skfem", "--version"], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0 and res.stdout.startswith("pfem-skfem ")


def test_plot_calls_plot_run(tmp_path, monkeypatch, capsys):
    """`pfem-skfem plot RUN --frame N` hands the folder and frame to cutting.saved.plot_run."""
    calls = []
    monkeypatch.setattr("pfem_skfem.cutting.saved.plot_run",
                        lambda run_dir, frame=None, out_dir=None, replace=False:
                        calls.append((run_dir, frame, out_dir, replace))
                        or {"fields_png": run_dir / "f.png"})
    assert cli.main(["plot", str(tmp_path), "--frame", "3"]) == 0
    assert calls == [(tmp_path, 3, None, False)]
    assert str(tmp_path / "f.png") in capsys.readouterr().out


def test_memory_estimate_is_particles_times_bytes(monkeypatch, capsys, tmp_path):
    """The memory model (preflight.BASE_BYTES + BYTES_PER_PARTICLE × the particles predicted at the
    end of the cut) against a machine with 0.25 GB free: the demo (375 particles at the start, 585
    at the end of its 0.1 mm: 375 + 0.60 · 0.1 mm / (0.01 mm)² · (0.25 + 0.1) mm; 0.319 GB
    implicit, 0.307 GB explicit) is refused with exit 4 before any cloud is built, and the run
    folder is not created."""
    from pfem_skfem.cutting.planning import budget as preflight
    monkeypatch.setattr(preflight, "available_memory", lambda: 0.25e9)
    assert cli.main(["run", "--out", str(tmp_path / "o")]) == 4
    err = capsys.readouterr().err
    assert "needs about 0.3 GB (585 particles at the end of the cut × 32 kB, implicit) but 0.2 GB are available" in err
    assert not (tmp_path / "o").exists()
    assert cli.main(["check", str(demo_scene_path()), "--scheme", "explicit"]) == 4
    assert "585 particles at the end of the cut × 12 kB, explicit" in capsys.readouterr().err
    monkeypatch.setattr(preflight, "available_memory", lambda: 0.32e9)
    assert cli.main(["check", str(demo_scene_path())]) == 0
    assert "memory: about 0.32 GB (0.3 GB available)" in capsys.readouterr().out


def test_a_byte_order_mark_is_ignored(tmp_path, capsys):
    """A scene saved "UTF-8 with BOM" (Windows editors) is the same scene, not "Invalid statement"."""
    path = tmp_path / "bom.toml"
    path.write_text(DEMO.to_toml(), encoding="utf-8-sig")
    assert path.read_bytes()[:3] == b"\xef\xbb\xbf"
    assert cli.main(["check", str(path)]) == 0
    assert load_scene(path) == DEMO


def test_scheme_on_the_command_line_stands_for_a_missing_scheme_key(tmp_path, capsys):
    """`check --scheme explicit` on a scene without ``[scheme] name``: the option gives the key
    (without it the key is still required)."""
    lines = [ln for ln in DEMO.to_toml().splitlines() if not ln.startswith("name = \"implicit\"")]
    path = tmp_path / "noscheme.toml"
    path.write_text("\n".join(lines) + "\n")
    assert cli.main(["check", str(path)]) == 2
    assert "missing required key [scheme] name" in capsys.readouterr().err
    assert cli.main(["check", str(path), "--scheme", "explicit"]) == 0
    assert load_scene(path, "explicit").scheme.name == "explicit"


def test_the_input_battery_has_nothing_silent_and_no_traceback(tmp_path):
    """validation/verification/input_battery.py: every key of the schema with a wrong type, a
    non-finite or unknown value and a value out of range, malformed files and command lines. Each
    bad case is refused naming what is wrong; the valid ones pass."""
    from conftest import validation_script

    battery = validation_script("input_battery")
    cases = battery.cases()
    assert len(cases) >= 400
    outcomes = {}
    for i, case in enumerate(cases):
        folder = tmp_path / f"c{i}"
        folder.mkdir()
        outcome, code, message = battery.run_case(case, folder)
        outcomes.setdefault(outcome, []).append(f"{case.name} (exit {code}): {message}")
    assert set(outcomes) <= {"refused", "valid"}, {k: v[:5] for k, v in outcomes.items()
                                                    if k not in ("refused", "valid")}
    assert len(outcomes["valid"]) >= sum(c.valid is True for c in cases) >= 2   # CRLF, BOM


def test_the_fault_battery_has_nothing_silent_and_no_traceback(tmp_path):
    """The battery's faults in a run folder (each file of an interrupted tiny cut deleted,
    truncated, overwritten with garbage or replaced by a folder, then resume, plot or animate): each is
    refused naming the file, or succeeds where the file is not needed."""
    from conftest import validation_script

    battery = validation_script("input_battery")
    base = battery.interrupted_folder(tmp_path / "base")
    outcomes = {}
    for i, (command, file, fault) in enumerate(battery.fault_cases()):
        folder = tmp_path / f"f{i}"
        folder.mkdir()
        outcome, code, message = battery.run_fault(base, command, file, fault, folder)
        outcomes.setdefault(outcome, []).append(f"{command} {file} {fault} (exit {code}): {message}")
    assert set(outcomes) == {"refused", "valid"}, {k: v[:5] for k, v in outcomes.items()
                                                   if k not in ("refused", "valid")}
    assert len(outcomes["refused"]) + len(outcomes["valid"]) == 3 * 8 * 4   # commands, files, faults


def test_a_misspelt_key_or_section_gets_a_suggestion(tmp_path, capsys):
    text = DEMO.to_toml()
    cases = [(text.replace("travel_mm =", "travle_mm =", 1), "unknown key [cut] travle_mm (did you mean 'travel_mm'?)"),
             (text.replace("[mesh]", "[mesch]", 1), "unknown section [mesch] (did you mean 'mesh'?)"),
             (text.replace("[cut]\n", "[cut]\nzzz = 1\n", 1), "unknown key [cut] zzz; allowed:")]
    for i, (t, fragment) in enumerate(cases):
        path = tmp_path / f"s{i}.toml"
        path.write_text(t)
        assert cli.main(["check", str(path)]) == 2
        assert fragment in capsys.readouterr().err
    with pytest.raises(SceneError, match=r"unknown key \[cut\] travle_mm \(did you mean 'travel_mm'\?\)"):
        DEMO.replace(cut={"travle_mm": 0.05})


def test_run_json_and_plot_print_one_json_object(tmp_path, capsys, monkeypatch):
    """`run --json` prints only the summary's JSON (it parses), `run` without it a few lines that
    name the folder; `plot` prints one JSON object with paths as strings and the forces under the
    summary's names, and draws beside the run's own plots unless told to replace them."""
    import json
    from conftest import coarse_scene

    scene = tmp_path / "s.toml"
    scene.write_text(coarse_scene("implicit", travel=0.004, output={"plots": True}).to_toml())
    out = tmp_path / "o"
    assert cli.main(["run", str(scene), "--out", str(out), "--no-progress", "--json"]) == 0
    brief = json.loads(capsys.readouterr().out)
    assert brief["status"] == "completed" and brief["out"] == str(out)
    own = {name: (out / name).read_bytes() for name in ("fields.png", "forces.png")}
    assert cli.main(["plot", str(out), "--frame", "0"]) == 0
    plotted = json.loads(capsys.readouterr().out)
    assert plotted["fields_png"] == str(out / "fields_frame000.png")
    assert plotted["forces_png"] == str(out / "forces_replot.png")
    assert set(plotted["steady"]) <= {"Fc_N_per_mm", "Ff_N_per_mm"}
    assert {name: (out / name).read_bytes() for name in own} == own     # the run's own untouched
    assert cli.main(["plot", str(out), "--out", str(tmp_path / "p")]) == 0
    assert json.loads(capsys.readouterr().out)["fields_png"].startswith(str(tmp_path / "p"))
    (out / "fields.png").write_bytes(b"stale")
    assert cli.main(["plot", str(out), "--replace"]) == 0
    assert json.loads(capsys.readouterr().out)["fields_png"] == str(out / "fields.png")
    assert (out / "fields.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"       # redrawn in place
    # a folder with redrawn plots is still the run's own: --overwrite clears it
    assert cli.main(["run", str(scene), "--out", str(out), "--no-progress", "--overwrite"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("completed: implicit run") and f"outputs in {out}" in text
    assert not (out / "fields_frame000.png").exists()


def test_study_help_lists_its_exit_codes(capsys):
    from pfem_skfem.cutting.cli.study import STUDY_EXIT_CODES

    assert cli.main(["study", "--help"]) == 0
    text = capsys.readouterr().out
    assert "exit codes:" in text
    for code, meaning in STUDY_EXIT_CODES.items():
        assert f"  {code:<4} {meaning[:30]}" in text
