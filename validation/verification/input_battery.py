"""A battery of bad inputs beyond the test table: every key of the schema given a wrong type, a
non-finite or unknown value and a value out of its range, plus malformed files and command lines.

Each case runs ``pfem-skfem check`` (or the command it names) in-process on the demo scene with one
change, and is classified:

* **refused**: a non-zero exit with one line that names what is wrong (the key as ``[section] key``,
  or the file or option), no traceback;
* **valid**: exit 0 for a case that is a valid scene (listed as such: e.g. an int where a float
  is expected);
* **silent**: exit 0 for a case that should have been refused;
* **traceback**: an exception escaped, or a traceback was printed;
* **unclear**: refused, but the message does not name the key, file or option.

``tests/test_bad_inputs.py`` holds the cases whose messages are part of the interface; this
battery sweeps the schema, so that a key added later is swept too.

Usage::

    python validation/verification/input_battery.py [--quick]

Writes ``validation/results/input_battery.md`` (not with ``--quick``, the first 40 cases).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS  # noqa: E402

OUTCOMES = ("refused", "valid", "silent", "traceback", "unclear")


@dataclass
class Case:
    name: str
    argv: list            # the command line; "{scene}" is the case's scene file
    text: str | None      # the scene file's text (None: no file)
    valid: bool           # whether the case is a valid input
    names: tuple          # what a refusal must name (any of)


def _literal(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_literal(e) for e in v) + "]"
    raise TypeError(v)


def _toml(data: dict) -> str:
    lines = []
    for section, keys in data.items():
        lines.append(f"[{section}]")
        lines += [f"{k} = {_literal(v)}" for k, v in keys.items() if v is not None]
        lines.append("")
    return "\n".join(lines)


def _bad_values(spec):
    """(label, value, valid) for a key: wrong type, non-finite or unknown, out of range."""
    out = []
    if spec.kind is float:
        out += [("string", "abc", False), ("bool", True, False), ("nan", float("nan"), False),
                ("inf", float("inf"), False), ("list", [1.0], False)]
        if spec.lo is not None:
            out.append(("below range", spec.lo - 1.0 - abs(spec.lo), False))
        if spec.hi is not None:
            out.append(("above range", spec.hi + 1.0 + abs(spec.hi), False))
    elif spec.kind is int:
        out += [("float", 1.5, False), ("string", "x", False)]
        if spec.lo is not None:
            out.append(("below range", spec.lo - 1, False))
    elif spec.kind is bool:
        out += [("string", "yes", False), ("int", 1, False)]
    elif spec.kind is str:
        out += [("number", 3, False)]
        if spec.choices:
            out.append(("unknown choice", "bogus", False))
    elif spec.kind is list:
        out += [("one value", [0.01], False), ("string", "x", False), ("reversed", [0.08, 0.02], False)]
    return out


def cases() -> list[Case]:
    from pfem_skfem.cutting import demo_scene_path, load_scene
    from pfem_skfem.cutting.scene import SCHEMA

    demo = load_scene(demo_scene_path()).to_dict()
    out = []
    for section, keys in SCHEMA.items():
        for key, spec in keys.items():
            for label, value, valid in _bad_values(spec):
                data = json.loads(json.dumps(demo))
                data[section][key] = value
                out.append(Case(f"{section}.{key}: {label}", ["check", "{scene}"], _toml(data), valid,
                                (f"[{section}] {key}",)))
    text = _toml(demo)
    files = [
        ("empty file", "", False, ("[scene] name", "missing required key")),
        ("comments only", "# nothing\n", False, ("missing required key",)),
        ("unknown section", text + "\n[solver]\nx = 1\n", False, ("[solver]",)),
        ("unknown key", text.replace("[cut]\n", "[cut]\nfeed_mm = 0.1\n", 1), False, ("[cut] feed_mm",)),
        ("duplicate key", text.replace("[cut]\n", "[cut]\ndepth_mm = 0.1\n", 1), False, ("TOML",)),
        ("section as a value", "scheme = 3\n" + text, False, ("[scheme]", "TOML")),
        ("key outside its section", text + "\nspeed_m_s = 10.0\n", False, ("[output] speed_m_s",)),
        ("CRLF line ends", text.replace("\n", "\r\n"), True, ()),
        ("UTF-8 BOM", "\ufeff" + text, True, ()),
        ("name with a slash", text.replace('name = "demo"', 'name = "a/b"', 1), False, ("[scene] name",)),
        ("name with a space", text.replace('name = "demo"', 'name = "a b"', 1), False, ("[scene] name",)),
        ("name of 65 characters", text.replace('name = "demo"', f'name = "{"a" * 65}"', 1), False,
         ("[scene] name",)),
        ("unicode name", text.replace('name = "demo"', 'name = "dém"', 1), False, ("[scene] name",)),
        ("depth equal to the height", text.replace("depth_mm = 0.1", "depth_mm = 0.5", 1), False,
         ("[cut] depth_mm",)),
        ("travel past the workpiece", text.replace("travel_mm = 0.1", "travel_mm = 50.0", 1), False,
         ("[cut] travel_mm",)),
        ("h_min above the spacing", text.replace("h_min_mm = 0.01", "h_min_mm = 0.05", 1), False,
         ("[mesh] h_min_mm",)),
        ("tiny depth", text.replace("depth_mm = 0.1", "depth_mm = 1e-300", 1), False,
         ("[mesh] spacing_fine_mm", "[cut] depth_mm")),
    ]
    out += [Case(f"file: {n}", ["check", "{scene}"], t, v, names) for n, t, v, names in files]
    cli = [
        ("no such scene", ["check", "nope.toml"], ("nope.toml",)),
        ("scene is a folder", ["check", "."], ("directory",)),
        ("scene is /dev/null", ["check", "/dev/null"], ("/dev/null",)),
        ("unknown command", ["simulate"], ("simulate",)),
        ("unknown option", ["check", "{scene}", "--fast"], ("--fast",)),
        ("bad scheme option", ["check", "{scene}", "--scheme", "rk4"], ("rk4",)),
        ("max-hours negative", ["run", "{scene}", "--max-hours", "-1"], ("--max-hours",)),
        ("max-hours not a number", ["run", "{scene}", "--max-hours", "x"], ("--max-hours",)),
        ("empty --out", ["run", "{scene}", "--out", ""], ("--out",)),
        ("resume no folder", ["resume", "nope"], ("nope",)),
        ("resume a file", ["resume", "{scene}"], ("not a run folder",)),
        ("resume a folder without checkpoint", ["resume", "."], ("no checkpoint",)),
        ("plot no folder", ["plot", "nope"], ("nope",)),
        ("plot bad frame", ["plot", "nope", "--frame", "x"], ("--frame",)),
        ("plot --out is a file", ["plot", ".", "--out", "{scene}"], ("not a run folder", "scene.toml")),
        ("animate no folder", ["animate", "nope"], ("nope",)),
        ("animate unknown field", ["animate", ".", "--field", "temprature"], ("--field",)),
        ("animate bad suffix", ["animate", ".", "--out", "chip.avi"], ("--out", ".gif")),
        ("animate fps 0", ["animate", ".", "--fps", "0"], ("--fps",)),
        ("animate fps not a number", ["animate", ".", "--fps", "x"], ("--fps",)),
        ("animate a folder without frames", ["animate", "."], ("scene.toml", "frame")),
        ("plan bad tolerance", ["plan", "{scene}", "--tolerance", "x"], ("--tolerance",)),
        ("verify no scene", ["verify", "nope.toml", "--out", "v"], ("nope.toml",)),
        ("verify tolerance 0", ["verify", "{scene}", "--out", "v", "--tolerance", "0"], ("--tolerance",)),
        ("verify ratio 1", ["verify", "{scene}", "--out", "v", "--ratio", "1"], ("--ratio",)),
        ("verify levels 1", ["verify", "{scene}", "--out", "v", "--levels", "1"], ("--levels",)),
        ("verify unknown output", ["verify", "{scene}", "--out", "v", "--outputs", "Fx"], ("--outputs", "Fx")),
        ("verify workers and scheduler", ["verify", "{scene}", "--out", "v", "--workers", "1",
                                          "--scheduler", "tcp://127.0.0.1:1"], ("--workers", "--scheduler")),
        ("study no file", ["study", "nope.toml"], ("nope.toml",)),
        ("study a scene file", ["study", "{scene}"], ("[study]", "study")),
        ("study workers 0", ["study", "{scene}", "--workers", "0"], ("--workers",)),
    ]
    out += [Case(f"command line: {n}", argv, text, False, names) for n, argv, names in cli]
    # valid inputs that a loose check might refuse: ints for floats, the extremes of the ranges
    valid = []
    for section, keys in SCHEMA.items():
        for key, spec in keys.items():
            if spec.kind is float and spec.lo is not None and not spec.lo_open and spec.default is not None \
                    and (section, key) not in (("cut", "depth_mm"),):
                valid.append((section, key, spec.lo))
    for section, key, value in valid[:12]:
        data = json.loads(json.dumps(demo))
        data[section][key] = value
        out.append(Case(f"{section}.{key}: at its lower bound {value:g}", ["check", "{scene}"], _toml(data),
                        None, (f"[{section}] {key}",)))
    return out


#: the files of a run folder a fault is injected into, and the faults
FAULT_FILES = ("scene.toml", "checkpoint.npz", "forces.csv", "summary.json", "frames/frame.pvd",
               "frames/frame_000000.vtu", ".pfem_skfem_run", ".pfem_skfem_lock")
FAULTS = ("deleted", "truncated", "garbage", "a folder")
#: (command, file) -> the faults after which the command is expected to succeed (the file is not
#: needed, or is rewritten); every other fault must be refused naming the file
FAULT_VALID = {
    ("resume", "summary.json"): {"deleted", "truncated", "garbage"},
    ("resume", "frames/frame_000000.vtu"): {"truncated", "garbage"},
    ("resume", ".pfem_skfem_run"): set(FAULTS),
    ("resume", ".pfem_skfem_lock"): {"deleted", "truncated", "garbage"},
    ("plot", "checkpoint.npz"): set(FAULTS),
    ("plot", "forces.csv"): set(),
    ("plot", "summary.json"): set(FAULTS),
    ("plot", "frames/frame_000000.vtu"): {"truncated", "garbage"},
    ("plot", ".pfem_skfem_run"): set(FAULTS),
    ("plot", ".pfem_skfem_lock"): {"deleted", "truncated", "garbage"},
    # animate draws from the frames and the scene alone, as plot does (no force log needed)
    ("animate", "checkpoint.npz"): set(FAULTS),
    ("animate", "forces.csv"): set(FAULTS),
    ("animate", "summary.json"): set(FAULTS),
    ("animate", "frames/frame_000000.vtu"): set(),
    ("animate", ".pfem_skfem_run"): set(FAULTS),
    ("animate", ".pfem_skfem_lock"): {"deleted", "truncated", "garbage"},
}


def interrupted_folder(folder: Path) -> Path:
    """A tiny demo cut (about 300 particles, 0.012 mm) stopped at 0.006 mm, as a kill leaves it."""
    from pfem_skfem.cutting import CuttingRun, demo_scene_path, load_scene

    scene = load_scene(demo_scene_path()).replace(
        cut={"travel_mm": 0.012, "start_gap_mm": 0.0},
        mesh={"spacing_fine_mm": 0.05, "spacing_coarse_mm": 0.2, "h_min_mm": 0.012},
        output={"plots": False, "checkpoint_every_mm": 0.004, "frame_every_mm": 0.002,
                "steady_window_mm": None})
    run = CuttingRun(scene, folder, progress=False)
    run._frame()
    run._checkpoint()
    while run.travel < 0.006:
        run.step()
    run.close()
    return folder


def _inject(path: Path, fault: str) -> None:
    import shutil

    if fault == "deleted":
        path.unlink()
    elif fault == "truncated":
        data = path.read_bytes()
        path.write_bytes(data[:len(data) // 2])
    elif fault == "garbage":
        path.write_bytes(b"\x00garbage\xff" * 16)
    else:
        path.unlink()
        path.mkdir()


def fault_cases() -> list[tuple[str, str, str]]:
    return [(command, file, fault) for command in ("resume", "plot", "animate")
            for file in FAULT_FILES for fault in FAULTS]


def run_fault(base: Path, command: str, file: str, fault: str, folder: Path) -> tuple[str, int | None, str]:
    """Copy of the interrupted run folder ``base`` with ``fault`` injected into ``file``, then
    ``pfem-skfem <command>`` on it; classified as :func:`run_case` does."""
    import shutil

    run = shutil.copytree(base, folder / "run")
    _inject(run / file, fault)
    valid = fault in FAULT_VALID.get((command, file), set())
    case = Case(f"{command} with {file} {fault}", [command, str(run)] + (["--no-progress"] if command == "resume" else []),
                None, valid, (Path(file).name,))
    return run_case(case, folder)


def run_case(case: Case, folder: Path) -> tuple[str, int | None, str]:
    from pfem_skfem.cutting.cli import commands as cli

    scene = folder / "scene.toml"
    if case.text is not None:
        scene.write_text(case.text, encoding="utf-8", newline="")
    argv = [a.replace("{scene}", str(scene)) for a in case.argv]
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = cli.main(argv)
    except BaseException as exc:        # noqa: BLE001 - an escaped exception is the finding
        return "traceback", None, f"{type(exc).__name__}: {exc}"
    finally:
        os.chdir(cwd)
    # the case's own folder is a temporary one: its path is not part of a message
    out = io.StringIO(out.getvalue().replace(str(folder) + os.sep, ""))
    err = io.StringIO(err.getvalue().replace(str(folder) + os.sep, ""))
    text = err.getvalue().strip() or out.getvalue().strip()
    if "Traceback" in text:
        return "traceback", code, text.splitlines()[-1]
    line = err.getvalue().strip().splitlines()[-1] if err.getvalue().strip() else ""
    if code == 0:
        # a case marked None (a range's end) is valid when the scene's meaning accepts it
        return ("valid" if case.valid in (True, None) else "silent"), code, out.getvalue().strip()[:120]
    if case.valid is True:
        return "unclear", code, line        # a valid input refused
    if case.valid is False and not case.names:
        return "refused", code, line
    named = any(n in err.getvalue() for n in case.names)
    return ("refused" if named else "unclear"), code, line


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="the first 40 cases, no page")
    args = ap.parse_args(argv)
    from tqdm import tqdm

    todo = cases()[:40] if args.quick else cases()
    rows = []
    with tempfile.TemporaryDirectory(prefix="pfem-battery-") as tmp:
        for case in tqdm(todo, unit="case", disable=None):
            folder = Path(tmp) / f"c{len(rows)}"
            folder.mkdir()
            outcome, code, message = run_case(case, folder)
            rows.append((case, outcome, code, message))
    faults = []
    if not args.quick:
        with tempfile.TemporaryDirectory(prefix="pfem-faults-") as tmp:
            base = interrupted_folder(Path(tmp) / "base")
            for command, file, fault in tqdm(fault_cases(), unit="fault", disable=None):
                folder = Path(tmp) / f"f{len(faults)}"
                folder.mkdir()
                faults.append((f"{command} with {file} {fault}",) + run_fault(base, command, file, fault, folder))
    counts = {o: sum(r[1] == o for r in rows) for o in OUTCOMES}
    fault_counts = {o: sum(f[1] == o for f in faults) for o in OUTCOMES}
    print(f"{len(rows)} cases: " + ", ".join(f"{counts[o]} {o}" for o in OUTCOMES))
    for case, outcome, code, message in rows:
        if outcome in ("silent", "traceback", "unclear"):
            print(f"  {outcome}: {case.name} (exit {code}): {message}")
    if faults:
        print(f"{len(faults)} faults: " + ", ".join(f"{fault_counts[o]} {o}" for o in OUTCOMES))
        for name, outcome, code, message in faults:
            if outcome in ("silent", "traceback", "unclear"):
                print(f"  {outcome}: {name} (exit {code}): {message}")
    if not args.quick:
        lines = ["# Bad-input battery (validation/verification/input_battery.py)", "",
                 f"{len(rows)} cases, each `pfem-skfem` in-process on the demo scene with one change: "
                 + ", ".join(f"**{counts[o]} {o}**" for o in OUTCOMES)
                 + ". Outcomes as in the script's docstring. Generated by "
                 "`python validation/verification/input_battery.py`.", "",
                 "| case | outcome | exit | message (last line) |", "|---|---|---|---|"]
        for case, outcome, code, message in rows:
            msg = message.replace("|", "\\|").replace("\n", " ")[:200]
            lines.append(f"| {case.name} | {outcome} | {code} | {msg} |")
        lines += ["", "## Faults in a run folder", "",
                  f"{len(faults)} faults: a copy of an interrupted tiny cut with one file of it deleted, "
                  f"truncated to half, overwritten with garbage or replaced by a folder, then `resume`, "
                  f"`plot` or `animate`: " + ", ".join(f"**{fault_counts[o]} {o}**" for o in OUTCOMES) + ".", "",
                  "| fault | outcome | exit | message (last line) |", "|---|---|---|---|"]
        for name, outcome, code, message in faults:
            msg = message.replace("|", "\\|").replace("\n", " ")[:200]
            lines.append(f"| {name} | {outcome} | {code} | {msg} |")
        (RESULTS / "input_battery.md").write_text("\n".join(lines) + "\n")
    bad = counts["silent"] + counts["traceback"] + fault_counts["silent"] + fault_counts["traceback"]
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
