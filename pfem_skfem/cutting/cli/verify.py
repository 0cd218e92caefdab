"""The ``pfem-skfem verify`` subcommand: how far a scene's outputs are from their mesh-converged
values, from a sequence of mesh levels run as a resumable study (:mod:`pfem_skfem.verify`)."""

from __future__ import annotations

import argparse
import math
import os
import sys
from contextlib import contextmanager

__all__ = ["add_parser", "command"]

#: what each option allows (the refusals name it)
TOLERANCE_MAX = 100.0


def add_parser(sub, epilog: str = "") -> argparse.ArgumentParser:
    """Add ``verify`` to the subparsers ``sub`` of the main parser."""
    from ...verify import DEFAULT_LEVELS, OUTPUTS
    from ...verify.levels import MAX_LEVELS, MAX_RATIO

    p = sub.add_parser(
        "verify", help="error bars of a scene's outputs from a sequence of mesh levels (resumable)",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=epilog,
        description="Run the scene on meshes h_min*R^k (the initial spacings scaled alike), "
                    "coarsest first, as a study (one folder per level, resumable), and after each "
                    "level compute per output the observed order, the extrapolated value and the "
                    "error bar of the finest level (GCI; least squares for oscillating sequences). "
                    "Stops when every output's bar is below the tolerance, the levels are done, or "
                    "before a level that would pass --max-hours. Writes verify.md, .csv, .json.")
    p.add_argument("scene", help="scene TOML file (its mesh is level 0)")
    p.add_argument("--tolerance", type=float, default=2.0, metavar="PCT",
                   help=f"error bar wanted, %% of the value, in (0, {TOLERANCE_MAX:g}] (default 2)")
    p.add_argument("--out", required=True, metavar="DIR", help="the verification's folder")
    p.add_argument("--outputs", default="Fc,Ff,Tmax,chip", metavar="LIST",
                   help=f"comma-separated, of {','.join(OUTPUTS)} (default all)")
    p.add_argument("--levels", type=int, default=DEFAULT_LEVELS, metavar="N",
                   help=f"levels at most, in [2, {MAX_LEVELS}] (--refine: [4, {MAX_LEVELS}]; "
                        f"default {DEFAULT_LEVELS})")
    p.add_argument("--ratio", type=float, default=math.sqrt(2.0), metavar="R",
                   help=f"refinement ratio between levels, in (1, {MAX_RATIO:g}] (default sqrt 2)")
    p.add_argument("--refine", action="store_true",
                   help="two levels coarser than the scene, the scene, then finer ones (default: "
                        "the scene's mesh is the finest)")
    p.add_argument("--scheme", choices=("explicit", "implicit"), help="override [scheme] name")
    p.add_argument("--workers", type=int, help="LocalCluster workers (default: one per core)")
    p.add_argument("--scheduler", help="address of a running dask scheduler")
    p.add_argument("--max-hours", type=float, default=24.0, metavar="H",
                   help="start no level whose estimated CPU time would take the verification "
                        "past H hours (default 24)")
    p.add_argument("--no-step-check", action="store_true",
                   help="implicit: skip the run at twice the steps per mm on the finest level")
    p.add_argument("--json", action="store_true",
                   help="print only the report's JSON on stdout (progress on stderr)")
    return p


def _checked(args) -> list[str]:
    """The options refused before any work (exit 2), or the output names."""
    from ...verify import OUTPUTS
    from ...verify.levels import MAX_LEVELS, MAX_RATIO
    from .commands import InputError

    if not (math.isfinite(args.tolerance) and 0.0 < args.tolerance <= TOLERANCE_MAX):
        raise InputError(f"--tolerance = {args.tolerance:g} must be > 0 and <= {TOLERANCE_MAX:g} "
                         f"(percent)")
    if not (math.isfinite(args.ratio) and 1.0 < args.ratio <= MAX_RATIO):
        raise InputError(f"--ratio = {args.ratio:g} must be > 1 and <= {MAX_RATIO:g}")
    low = 4 if args.refine else 2
    if not (low <= args.levels <= MAX_LEVELS):
        why = " with --refine (two coarser, the scene, and a finer one)" if args.refine else ""
        raise InputError(f"--levels = {args.levels} must be >= {low} and <= {MAX_LEVELS}{why}")
    names = [s.strip() for s in args.outputs.split(",") if s.strip()]
    unknown = [n for n in names if n not in OUTPUTS]
    if not names or unknown:
        raise InputError(f"--outputs {args.outputs!r}: {', '.join(map(repr, unknown)) or 'empty'} "
                         f"unknown; allowed: {', '.join(OUTPUTS)} (comma-separated)")
    if len(set(names)) != len(names):
        raise InputError(f"--outputs {args.outputs!r} names an output twice")
    if args.workers is not None and args.scheduler is not None:
        raise InputError("--workers and --scheduler exclude each other: --workers sizes a "
                         "LocalCluster, --scheduler uses a running one")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers = {args.workers} must be >= 1")
    if not (math.isfinite(args.max_hours) and args.max_hours > 0):
        raise InputError(f"--max-hours must be > 0, got {args.max_hours!r}")
    if not args.out.strip():
        raise InputError("--out must name a folder, got an empty string")
    return names


@contextmanager
def _stdout_to_stderr(active: bool):
    """With --json, file descriptor 1 points at stderr while the levels run (the dask workers
    inherit it), so that stdout carries the JSON alone."""
    if not active:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


def command(args) -> int:
    """Carry out ``pfem-skfem verify``; 0 when the verification ran, 1 if a level failed."""
    from pathlib import Path

    from ...verify import VerifyError, dumps, verify, write_report
    from ..planning import OutOfMemory
    from ..run import RunFolderError
    from ..scene import SceneError, load_scene
    from ..study import StudyError
    from .commands import InputError, OutputError, _check_writable, _error

    try:
        names = _checked(args)
        scene = load_scene(args.scene, args.scheme)
        out = Path(args.out)
        _check_writable(out)
    except (InputError, SceneError) as err:
        return _error(2, f"error: {err}")
    except OutputError as err:
        return _error(3, f"I/O error: {err}")
    try:
        with _stdout_to_stderr(args.json):
            report = verify(scene, out, tolerance_pct=args.tolerance, outputs=names,
                            levels=args.levels, ratio=args.ratio, refine=args.refine,
                            workers=args.workers, scheduler=args.scheduler,
                            max_hours=args.max_hours, step_check=not args.no_step_check)
            paths = write_report(report, out)
    except (VerifyError, SceneError, StudyError, RunFolderError) as err:
        if isinstance(err, OSError):
            return _error(3, f"I/O error: {err}")
        return _error(2, f"error: {err}")
    except KeyboardInterrupt:
        return _error(130, f"interrupted; `pfem-skfem verify` with the same --out {out} goes on "
                           f"from the levels done")
    except (OutOfMemory, MemoryError) as err:
        return _error(4, f"out of memory: {err}")
    except OSError as err:
        return _error(3, f"I/O error: {err}")
    failed = any(r["state"] != "done" for r in report["levels"])
    if args.json:
        print(dumps(report))
    else:
        rec = report["recommended"]
        for key, o in report["outputs"].items():
            bar = "pending" if o["error_bar_pct"] is None else f"± {o['error_bar_pct']:.3g} %"
            print(f"{key:20s} {o['value'] if o['value'] is not None else '–'!s:>12.8} {bar:>12s} "
                  f"{o['convergence']}")
        print(f"stopped: {report['stopped']}")
        print("recommended: " + (f"h_min {rec['h_min_mm']:.6g} mm ({rec['cpu_s_per_mm']:.3g} CPU "
                                 f"s/mm, ± {rec['estimated_error_pct']:.3g} %)"
                                 if rec["h_min_mm"] is not None else f"none ({rec['reason']})"))
        print(f"report in {paths['md']}")
    return 1 if failed else 0
