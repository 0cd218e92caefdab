"""Command-line entry point ``pfem-skfem`` (also ``python -m pfem_skfem``).

Every input is checked before any work (:mod:`~pfem_skfem.cutting.scene`, :mod:`~pfem_skfem.cutting.planning`, the output folder, the
checkpoint of a resume); a refusal is one line naming what is wrong and what is allowed, with its
own exit code (:data:`EXIT_CODES`). A failure after the start is one line too, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

__all__ = ["main", "EXIT_CODES", "InputError", "OutputError"]

#: exit code → meaning, as documented in ``pfem-skfem --help``
EXIT_CODES = {
    0: "done",
    1: "the run failed numerically (the last good state is in the output folder)",
    2: "invalid input: a scene, option or folder refused before any work",
    3: "I/O error: an output folder that cannot be written, an unreadable checkpoint",
    4: "out of memory (estimated before the start, or hit during the run)",
    130: "interrupted (a resumable checkpoint was written)",
    143: "terminated by SIGTERM (a resumable checkpoint was written)",
}

DESCRIPTION = """\
2D orthogonal metal cutting with the Particle Finite Element Method.

  pfem-skfem run [SCENE]     run a scene (without SCENE: the shipped demo, about a minute)
  pfem-skfem check SCENE     validate a scene and print its estimated steps, wall time, memory
  pfem-skfem resume DIR      continue an interrupted run from its checkpoint
  pfem-skfem plot DIR        redraw the force and field plots of a saved run
  pfem-skfem animate DIR     watch the chip form: the frames of a saved run as a GIF or MP4
  pfem-skfem plan SCENE      predict each scheme's cost from seconds of calibration, recommend one
  pfem-skfem study FILE      run a study file of cases on dask.distributed (resumable)
  pfem-skfem verify SCENE    error bars of the outputs from mesh levels, a mesh to recommend"""

EPILOG = "exit codes:\n" + "\n".join(f"  {code:<4} {text}" for code, text in EXIT_CODES.items())


class InputError(ValueError):
    """An option or folder given on the command line is refused (exit code 2)."""


class OutputError(OSError):
    """An output folder cannot be written or a checkpoint cannot be read (exit code 3)."""


def _version() -> str:
    from ... import __version__
    return __version__


def _parser() -> argparse.ArgumentParser:
    raw = argparse.RawDescriptionHelpFormatter
    p = argparse.ArgumentParser(prog="pfem-skfem", description=DESCRIPTION, epilog=EPILOG,
                                formatter_class=raw)
    p.add_argument("--version", action="version", version=f"pfem-skfem {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    r = sub.add_parser("run", help="run a scene (default: the shipped demo)", epilog=EPILOG,
                       formatter_class=raw)
    r.add_argument("scene", nargs="?", help="scene TOML file (default: the demo scene)")
    r.add_argument("--scheme", choices=("explicit", "implicit"), help="override [scheme] name")
    r.add_argument("--out", help="output folder (default: runs/<scene name>_<scheme>)")
    r.add_argument("--overwrite", action="store_true", help="clear an earlier run's folder first (only a run's own files; a folder holding anything else is refused)")
    r.add_argument("--max-hours", type=float, default=24.0, metavar="H",
                   help="refuse a run estimated above H hours of wall time (default 24)")
    r.add_argument("--force", action="store_true", help="run even above --max-hours")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--json", action="store_true",
                   help="print only the summary's JSON on stdout (the output folder is in it)")
    s = sub.add_parser("resume", help="continue an interrupted run from its checkpoint",
                       epilog=EPILOG, formatter_class=raw)
    s.add_argument("dir", help="output folder of the run")
    s.add_argument("--scheme", choices=("explicit", "implicit"),
                   help="go on with this scheme from the checkpoint (default: the run's own)")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.add_argument("--json", action="store_true",
                   help="print only the summary's JSON on stdout (the output folder is in it)")
    c = sub.add_parser("check", help="validate a scene and estimate its cost, run nothing",
                       epilog=EPILOG, formatter_class=raw)
    c.add_argument("scene", help="scene TOML file")
    c.add_argument("--scheme", choices=("explicit", "implicit"), help="override [scheme] name")
    g = sub.add_parser("plot", help="redraw the plots of a saved run", epilog=EPILOG,
                       formatter_class=raw)
    g.add_argument("dir", metavar="RUN", help="output folder of the run")
    g.add_argument("--frame", type=int, metavar="N", help="frame to draw (default: the last)")
    g.add_argument("--out", metavar="DIR", help="folder of the plots (default: the run folder)")
    g.add_argument("--replace", action="store_true",
                   help="write fields.png and forces.png, replacing the run's own (default: "
                        "fields_frame<N>.png and forces_replot.png beside them)")
    a = sub.add_parser("animate", help="the frames of a saved run as an animation with the tool",
                       epilog=EPILOG, formatter_class=raw)
    a.add_argument("dir", metavar="RUN", help="output folder of the run")
    a.add_argument("--field", default="temperature",
                   help="field to colour (default temperature; e.g. von_mises, eps_p, pressure)")
    a.add_argument("--out", metavar="FILE",
                   help="chip.gif or chip.mp4 (mp4 needs ffmpeg; default RUN/chip_<field>.gif)")
    a.add_argument("--fps", type=float, default=8.0, help="frames per second (default 8)")
    n = sub.add_parser("plan", help="predict the cost of each scheme from seconds of calibration",
                       epilog=EPILOG, formatter_class=raw)
    n.add_argument("scene", help="scene file")
    n.add_argument("--tolerance", type=float, default=2.0, metavar="PCT",
                   help="error allowed in F_c and F_f against the converged reference, %% (default 2)")
    n.add_argument("--json", action="store_true", help="print the plan as JSON")
    from .study import add_parser as add_study
    add_study(sub)
    from .verify import add_parser as add_verify
    add_verify(sub, EPILOG)
    return p


def _plan(args) -> int:
    """``pfem-skfem plan``: calibrate both schemes on the scene and print the prediction."""
    import json

    from ..planning import describe, plan
    from ..scene import load_scene

    if not (0.0 < args.tolerance <= 100.0):
        raise InputError(f"--tolerance = {args.tolerance:g} must be > 0 and <= 100 (percent)")
    scene = load_scene(args.scene)
    result = plan(scene, tolerance=args.tolerance)
    print(json.dumps(result, indent=1) if args.json else describe(result))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); return the exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = _parser()
    if not argv:
        parser.print_help()
        return 0
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:  # --help, --version (0) and argparse's usage errors (2)
        return exit_.code if isinstance(exit_.code, int) else 0
    if args.command is None:
        parser.print_help()
        return 0
    if args.command == "study":
        from .study import command as study_command
        return study_command(args)
    if args.command == "verify":
        from .verify import command as verify_command
        return verify_command(args)
    from ..planning import OutOfMemory, TooLong
    from ..run import RunFailure, RunFolderError, RunTerminated
    from ..scene import SceneError

    # before the start: everything refused here is the input's fault
    try:
        if args.command == "check":
            return _check(args)
        if args.command == "plot":
            return _plot(args)
        if args.command == "animate":
            return _animate(args)
        if args.command == "plan":
            return _plan(args)
        start = _prepare_resume(args) if args.command == "resume" else _prepare_run(args)
    except (SceneError, InputError, TooLong) as err:
        return _error(2, f"error: {err}")
    except (OutputError, OSError) as err:
        return _error(3, f"I/O error: {err}")
    except MemoryError as err:   # OutOfMemory, or the cloud itself did not fit
        return _error(4, f"out of memory: {err or 'the workpiece does not fit in memory'}")

    # after the start: a failure is the run's, and says where its last good state is
    out, go = start
    try:
        summary = go()
    except RunFolderError as err:   # an existing run folder, or a completed run to resume
        if isinstance(err, OSError):  # a folder that cannot be created or written: the disk's
            return _error(3, f"I/O error: {err}")
        return _error(2, f"error: {err}")
    except RunFailure as err:
        return _error(1, f"run failed: {err}\nthe last good state is in {out} "
                         f"(failure.vtu, checkpoint.npz)")
    except RunTerminated:
        return _error(143, f"terminated (SIGTERM); continue with `pfem-skfem resume {out}`")
    except KeyboardInterrupt:
        return _error(130, f"interrupted; continue with `pfem-skfem resume {out}`")
    except MemoryError:
        return _error(4, f"out of memory during the run; the last checkpoint is in {out}")
    except OSError as err:
        return _error(3, f"I/O error during the run: {err}\nthe last checkpoint is in {out}: once "
                         f"the disk is writable, `pfem-skfem resume {out}` continues it exactly")
    except Exception as err:  # noqa: BLE001 - one named line, never a traceback
        return _error(1, f"run failed: unexpected {type(err).__name__}: {err}; "
                         f"the last checkpoint is in {out}")
    steady = summary.get("steady", {})
    keys = ("status", "scheme", "steps", "remeshes", "particles_end", "travel_mm")
    brief = {k: summary.get(k) for k in keys} | {"steady": steady, "out": str(out)}
    if getattr(args, "json", False):
        print(json.dumps(brief, indent=1))    # stdout parses as one JSON object
    else:
        print(_describe_run(brief))
    return 0


def _describe_run(brief: dict) -> str:
    """A finished run in a few lines (``--json`` prints the same as JSON)."""
    steady = brief["steady"] or {}

    def force(key):
        value = steady.get(key)
        return "not reached" if value is None else f"{value:.4g} N/mm"
    forces = (f"steady window mean: F_c {force('Fc_N_per_mm')}, F_f {force('Ff_N_per_mm')}")
    travel = brief.get("travel_mm")
    travel = "?" if travel is None else f"{travel:g}"
    return (f"{brief.get('status')}: {brief.get('scheme')} run, {travel} mm of travel in "
            f"{brief.get('steps')} steps, {brief.get('remeshes')} remeshes, "
            f"{brief.get('particles_end')} particles at the end\n{forces}\noutputs in "
            f"{brief['out']}")


def _error(code: int, message: str) -> int:
    print(f"pfem-skfem: {message}", file=sys.stderr)
    return code


def _warn(scene) -> None:
    from ..scene import scene_warnings
    for text in scene_warnings(scene):
        print(f"pfem-skfem: warning: {text}", file=sys.stderr)


def _check(args) -> int:
    from ..planning import estimate
    from ..scene import load_scene

    scene = load_scene(args.scene, args.scheme)
    scheme = scene.scheme.name
    print(f"{args.scene}: valid scene '{scene.name}' ({scheme}, {scene.cut.speed_m_s} m/s, "
          f"{scene.cut.travel_mm} mm)")
    _warn(scene)
    est = estimate(scene, scheme)
    print(est.describe())
    if est.scheme == "explicit" and est.wall_s > 24 * 3600.0:
        implicit = estimate(scene, "implicit")
        print(f"note: `pfem-skfem run` refuses an explicit run above --max-hours (default 24) "
              f"unless --force; the implicit scheme is estimated at {implicit.wall_s / 3600:.2g} h")
    elif est.wall_s > 24 * 3600.0:
        print("note: `pfem-skfem run` refuses a run above --max-hours (default 24) unless --force: "
              "lower [implicit] steps_per_mm or coarsen the mesh")
    return 0


def _prepare_run(args):
    """Validate scene, options and output folder; return (out, start) with start() the run."""
    from ..planning import preflight
    from ..run import run_scene
    from ..scene import demo_scene_path, load_scene

    scene = load_scene(args.scene or demo_scene_path(), args.scheme)
    scheme = scene.scheme.name
    if args.out is not None and not args.out.strip():
        raise InputError("--out must name a folder, got an empty string")
    if not (args.max_hours > 0):
        raise InputError(f"--max-hours must be > 0, got {args.max_hours!r}")
    out = Path(args.out) if args.out is not None else Path("runs") / f"{scene.name}_{scheme}"
    _check_writable(out)
    _warn(scene)
    preflight(scene, scheme, max_hours=args.max_hours, force=args.force)
    # the run-folder policy (refuse an existing folder unless --overwrite) is run_scene's
    return out, lambda: run_scene(scene, out, scheme=scheme, progress=not args.no_progress,
                                  overwrite=args.overwrite)


def _check_writable(out: Path) -> None:
    """Refuse an output folder that is a file, lies under a file, or cannot be written."""
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out} is a file, not a folder")
    parent = out
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"--out {out} lies under {parent}, which is a file, not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"--out {out}: {parent} is not writable")


def _prepare_resume(args):
    """Validate the run folder and its checkpoint; return (out, start) with start() the run."""
    from ..run import checkpoint
    from ..run import resume_run
    from ..scene import SceneError, check_formulation, parse_scene

    out = Path(args.dir)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out} is a file, not a run folder: resume takes the folder a run wrote")
    if not out.is_dir():
        raise InputError(f"run folder not found: {out}")
    ck_path = out / "checkpoint.npz"
    if not ck_path.is_file():
        raise InputError(f"no checkpoint in {out} (expected {ck_path}): nothing to resume")
    try:
        text = (out / "scene.toml").read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise OutputError(f"the scene of the run, {out / 'scene.toml'}, is unreadable: {err}") from None
    try:
        scene = parse_scene(text)
    except SceneError as err:     # the run's own scene, damaged since: name the file
        raise SceneError(f"the scene of the run, {out / 'scene.toml'}: {err}", err.problems) from None
    if args.scheme is not None:
        check_formulation(scene, args.scheme)     # what the other scheme lacks, before any work
    try:
        ck = checkpoint.read_checkpoint(ck_path)
        checkpoint.check_against_scene(ck, scene, ck_path, scene_file=out / "scene.toml")
        checkpoint.restore(ck)
    except checkpoint.CheckpointError as err:   # refused by its cause
        raise OutputError(str(err)) from None
    except Exception as err:  # noqa: BLE001 - np.load raises many kinds on a damaged file
        raise OutputError(f"checkpoint {ck_path} is unreadable ({type(err).__name__}: {err}): it is "
                          f"truncated, empty or not a checkpoint; start the run again") from None
    return out, lambda: resume_run(out, progress=not args.no_progress, scheme=args.scheme)


def _plot(args) -> int:
    run_dir = Path(args.dir)
    if not run_dir.is_dir():
        raise InputError(f"run folder not found: {run_dir}")
    from ..run.checkpoint import CheckpointError
    try:
        from ..saved import plot_run
    except ImportError:
        raise InputError("this version of pfem_skfem has no pfem_skfem.cutting.saved.plot_run") from None
    try:
        written = plot_run(run_dir, frame=args.frame, out_dir=args.out, replace=args.replace)
    except FileNotFoundError as err:
        raise InputError(f"{run_dir} is not a complete run folder: {err}") from None
    except CheckpointError as err:      # the folder's checkpoint is another scene's
        raise OutputError(str(err)) from None
    except (ValueError, IndexError) as err:
        raise InputError(f"cannot plot {run_dir}: {err}") from None
    # one JSON object, paths as strings, forces under the summary's names
    print(json.dumps({k: (str(v) if isinstance(v, Path) else v) for k, v in written.items()}, indent=1))
    return 0


def _animate(args) -> int:
    from ...io import FIELDS
    from ..saved.animate import animate_run, writer_for
    from ..run.checkpoint import CheckpointError

    run_dir = Path(args.dir)
    if not run_dir.is_dir():
        raise InputError(f"run folder not found: {run_dir}")
    if args.field not in FIELDS:
        raise InputError(f"--field {args.field!r} is not a field of a frame; allowed: "
                         f"{', '.join(FIELDS)}")
    if not (args.fps > 0 and args.fps <= 100):
        raise InputError(f"--fps = {args.fps:g} must be > 0 and <= 100 (frames per second)")
    out = Path(args.out) if args.out else run_dir / f"chip_{args.field}.gif"
    try:
        writer_for(out)
    except ValueError as err:
        raise InputError(str(err)) from None
    _check_writable(out.parent)
    try:
        written = animate_run(run_dir, args.field, out, fps=args.fps)
    except FileNotFoundError as err:
        raise InputError(f"{run_dir} is not a complete run folder: {err}") from None
    except CheckpointError as err:
        raise OutputError(str(err)) from None
    except (ValueError, IndexError) as err:
        raise InputError(f"cannot animate {run_dir}: {err}") from None
    print(json.dumps({k: v for k, v in written.items() if k not in ("times_s", "travels_mm")},
                     indent=1))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
