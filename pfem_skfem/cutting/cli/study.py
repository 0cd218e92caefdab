"""The ``pfem-skfem study`` subcommand: run, resume or list the cases of a study."""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_parser", "command", "STUDY_EXIT_CODES"]

#: exit code → meaning of ``pfem-skfem study``, as its ``--help`` lists them
STUDY_EXIT_CODES = {
    0: "every selected case is done (or --dry-run)",
    1: "one or more cases failed (each records its cause; --retry-failed runs them again)",
    2: "invalid input: a study file, option or case folder refused before any work",
    3: "I/O error: a study folder that cannot be written, an unreachable scheduler",
    130: "interrupted (each unfinished case keeps its checkpoint; the same command resumes)",
}


def add_parser(sub) -> argparse.ArgumentParser:
    """Add ``study`` to the subparsers ``sub`` of the main parser."""
    p = sub.add_parser(
        "study", help="run a study file of cases on dask.distributed (resumable)",
        description="Run every case of a study (scene x scheme x overrides), each in its own run "
                    "folder under the study folder, as tasks of dask.distributed; a done case is "
                    "skipped, an interrupted one resumes, a failed one is recorded with its cause.",
        epilog="exit codes:\n" + "\n".join(f"  {code:<4} {text}"
                                            for code, text in STUDY_EXIT_CODES.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", help="study TOML file, or a study folder made before (resumes it)")
    p.add_argument("--out", help="study folder (default: runs/<study name>)")
    p.add_argument("--scheduler", help="address of a running dask scheduler (default: a LocalCluster)")
    p.add_argument("--workers", type=int, help="LocalCluster workers (default: one per core)")
    p.add_argument("--retry-failed", action="store_true", help="run failed cases again")
    p.add_argument("--rerun-changed", action="store_true",
                   help="run anew the cases the edited study file changed (their results are replaced)")
    p.add_argument("--only", action="append", metavar="PATTERN",
                   help="run only the cases whose name matches this shell pattern (repeatable), "
                        "e.g. --only 'aisi4340_2*' ; the others stay as they are")
    p.add_argument("--order", choices=("longest", "shortest"), default="longest",
                   help="which cases start first by estimated cost (default longest: the study "
                        "ends on short cases; shortest: most finished cases in a limited time)")
    p.add_argument("--adopt", action="append", metavar="RESULTS.csv",
                   help="take the done rows of an earlier study's results table (e.g. the committed "
                        "validation/results/studies/<name>.csv) as done cases, so that a study "
                        "continues on a new machine without running them again (repeatable)")
    p.add_argument("--dry-run", action="store_true", help="list the cases and their cost, run nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def command(args) -> int:
    """Carry out ``pfem-skfem study``; exit code 0 when every case is done, 1 if any failed."""
    from ..run import RunFolderError
    from ..study import StudyError
    from ..study import adopt_rows, open_study, plan, run_study, select_cases

    if args.workers is not None and args.workers < 1:
        print(f"pfem-skfem: error: --workers = {args.workers} must be >= 1", file=sys.stderr)
        return 2
    try:
        study, folder = open_study(args.study, args.out, rerun_changed=args.rerun_changed,
                                   write=not args.dry_run)
        study = select_cases(study, args.only)
        for table in args.adopt or ():
            adopted, skipped = adopt_rows(study, folder, table)
            print(f"adopted {len(adopted)} done case(s) from {table}"
                  + "".join(f"\n  not adopted: {why}" for why in skipped), file=sys.stderr)
    except OSError as err:         # an --out that cannot be created or written
        print(f"pfem-skfem: I/O error: {err}", file=sys.stderr)
        return 3
    except (StudyError, RunFolderError) as err:    # RunFolderError: a case busy or not clearable
        print(f"pfem-skfem: error: {err}", file=sys.stderr)
        return 2
    if args.dry_run:
        rows = plan(study, folder)
        total = sum(r["estimated_wall_s"] for r in rows if r["state"] != "done")
        for r in rows:
            print(f"{r['name']:40s} {r['state']:8s} ~{r['estimated_steps']:>10d} steps "
                  f"~{r['estimated_wall_s'] / 3600:7.2f} h")
        print(f"{len(rows)} cases in {folder}; about {total / 3600:.1f} h of single-core work left "
              f"(estimate)")
        return 0
    try:
        rows = run_study(study, folder, scheduler=args.scheduler, workers=args.workers,
                         retry_failed=args.retry_failed, progress=not args.no_progress,
                         order=args.order)
    except KeyboardInterrupt:
        # run_study has closed the client and the cluster's workers; each case keeps its last
        # checkpoint (a partial case resumes from it)
        print(f"pfem-skfem: interrupted; the workers are stopped, and `pfem-skfem study {folder}` "
              f"resumes every unfinished case", file=sys.stderr)
        return 130
    except OSError as err:         # the scheduler unreachable, the study folder unwritable
        print(f"pfem-skfem: I/O error: {err}", file=sys.stderr)
        return 3
    failed = [r for r in rows if r["state"] == "failed"]
    print(f"{sum(r['state'] == 'done' for r in rows)} done, {len(failed)} failed, "
          f"{sum(r['state'] in ('pending', 'partial') for r in rows)} left; table in "
          f"{folder / 'results.md'}")
    return 1 if failed else 0
