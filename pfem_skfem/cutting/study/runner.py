"""Run a study's cases as tasks of ``dask.distributed``, resumably, with one progress bar.

By default a :class:`distributed.LocalCluster` with one single-threaded worker process per core
(BLAS and numba pinned to one thread each: :data:`~.study_case.THREAD_ENV`); with ``scheduler`` the
address of a running cluster, which is used as it is. The pattern is dask's own: ``Client.submit``
one task per case and ``as_completed`` to collect them (each task runs
:func:`~.study_case.run_case` on its case folder).

A study folder holds ``study.toml`` (the study file it was started with), ``cases/<name>/`` (one
case each, :mod:`.case`) and the results table ``results.csv`` / ``results.md``
(:mod:`.table`), rebuilt from the case folders after every finished case. Starting the same
study again skips the done cases, resumes the partial ones and, with ``retry_failed``, the failed
ones; a folder moved elsewhere resumes the same way (nothing in it names an absolute path).
"""

from __future__ import annotations

import dataclasses
import fnmatch
import os
import sys
from pathlib import Path

from .case import (THREAD_ENV, adopt_case, case_change, case_state, checked_case, prepare_case,
                   reset_case, run_case)
from .file import Study, StudyError, load_study
from .table import collect, estimate_case, read_table, write_tables

__all__ = ["adopt_rows", "open_study", "plan", "prepare_study", "run_study", "select_cases",
           "start_client"]


def open_study(source: str | Path, out: str | Path | None = None, *,
               rerun_changed: bool = False, write: bool = True) -> tuple[Study, Path]:
    """The study and its folder, from a study file (folder ``out`` or ``runs/<name>``) or from a
    study folder made before (its ``study.toml`` and case folders).

    A study file opened on a folder that holds cases of an earlier version of it: a case whose
    resolved scene or scheme has changed (:func:`~.case.case_change`) is refused, with the list of
    changed cases and what changed, unless ``rerun_changed``, which clears those cases (their
    results go) to run them anew; ``study.toml`` is rewritten only once the cases agree. A case
    folder whose ``case.json`` or ``scene.toml`` is unreadable is an error naming the case. With
    ``write=False`` (``--dry-run``) nothing is created or changed: the study and its folder are
    only read (a changed case is then reported, not refused)."""
    source = Path(source)
    if source.is_dir():
        if not (source / "study.toml").is_file():
            raise StudyError(f"{str(source)!r} is a folder without study.toml: not a study folder")
        folder = source
        text = (folder / "study.toml").read_text()
        cases = _cases_from_folder(folder)
        study = Study(name=folder.name, description="", cases=cases, text=text)
        return study, folder
    study = load_study(source)
    folder = Path(out) if out is not None else Path("runs") / study.name
    return study, prepare_study(study, folder, rerun_changed=rerun_changed, write=write)


def prepare_study(study: Study, folder: str | Path, *, rerun_changed: bool = False,
                  write: bool = True) -> Path:
    """Make (or check) the folder of a study read from its file or built in code (``pfem-skfem
    verify`` builds one per verification): refuse the cases an earlier version of it changed
    (unless ``rerun_changed``, which clears them), write ``study.toml`` and prepare every case
    folder; return the folder. The refusals and ``write=False`` are those of
    :func:`open_study`."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise StudyError(f"--out {str(folder)!r} is a file, not a folder")
    changed = [(case, why) for case in study.cases
               if (why := case_change(folder / "cases" / case.name, case.scene, case.scheme))]
    if not write:
        return folder
    if changed and not rerun_changed:
        listing = "; ".join(f"{case.name}: {why}" for case, why in changed[:5])
        more = f"; and {len(changed) - 5} more" if len(changed) > 5 else ""
        raise StudyError(f"{len(changed)} case(s) in {str(folder)!r} were made by another version of "
                         f"the study file ({listing}{more}): their results are not this file's. Run "
                         f"them anew with --rerun-changed (rerun_changed=True), or choose another --out")
    folder.mkdir(parents=True, exist_ok=True)
    for case, _ in changed:
        reset_case(folder / "cases" / case.name)
    (folder / "study.toml").write_text(study.text)
    for case in study.cases:
        prepare_case(folder / "cases" / case.name, case.name, case.scene, case.scheme, case.overrides)
    return folder


def _cases_from_folder(folder: Path):
    from ..scene import SceneError, parse_scene
    from .file import Case

    cases = []
    for case_dir in sorted((folder / "cases").iterdir()) if (folder / "cases").is_dir() else []:
        if not case_dir.is_dir():
            continue
        meta = checked_case(case_dir)        # a corrupt case is an error naming it, not a gap
        try:
            scene = parse_scene((case_dir / "scene.toml").read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, SceneError) as err:
            raise StudyError(f"case {case_dir.name!r}: its scene.toml is unreadable ({err}): "
                             f"repair it, or delete the case folder") from None
        cases.append(Case(name=meta["name"], scene=scene, scheme=meta["scheme"],
                          overrides=meta.get("overrides", {})))
    if not cases:
        raise StudyError(f"study folder {str(folder)!r} holds no cases")
    return tuple(cases)


def adopt_rows(study: Study, folder: Path, table: str | Path) -> tuple[list[str], list[str]]:
    """Take the done rows of an earlier results table (``--adopt``) as done cases of this study.

    A row is adopted when a case of the study has its name, scheme and overrides (as the table
    writes them) and nothing of that case has run in ``folder`` yet; a failed or unfinished row is
    not (it runs again). Returns (adopted case names, reasons why other rows of the table were not
    adopted)."""
    path = Path(table)
    if not path.is_file():
        raise StudyError(f"--adopt {str(table)!r}: no such results table")
    try:
        rows = read_table(path)
    except (OSError, ValueError, UnicodeDecodeError) as err:
        raise StudyError(f"--adopt {str(table)!r} is not a results.csv: {err}") from err
    if rows and "case" not in rows[0]:
        raise StudyError(f"--adopt {str(table)!r} is not a results.csv (no 'case' column)")
    cases = {c.name: c for c in study.cases}
    adopted, skipped = [], []
    for row in rows:
        name = row.get("case")
        case = cases.get(name)
        if case is None:
            skipped.append(f"{name}: not a case of study {study.name!r}")
            continue
        if row.get("state") != "done":
            skipped.append(f"{name}: {row.get('state')} in the table (it runs here)")
            continue
        overrides = " ".join(f"{k}={v}" for k, v in case.overrides.items())
        if row.get("scheme") != case.scheme or (row.get("overrides") or "") != overrides:
            skipped.append(f"{name}: its scheme or overrides differ from this study's case")
            continue
        case_dir = folder / "cases" / name
        if case_state(case_dir) != "pending" or (case_dir / "run").exists():
            skipped.append(f"{name}: already {case_state(case_dir)} in {folder}")
            continue
        adopt_case(case_dir, row, str(table))
        adopted.append(name)
    return adopted, skipped


def select_cases(study: Study, patterns: list[str] | None) -> Study:
    """The study restricted to the cases whose name matches one of the shell ``patterns``
    (``--only``); all of them when ``patterns`` is empty. A pattern that matches no case is an
    error that lists the case names, so that a typo does not run nothing in silence."""
    if not patterns:
        return study
    names = [case.name for case in study.cases]
    for pattern in patterns:
        if not fnmatch.filter(names, pattern):
            raise StudyError(f"--only {pattern!r} matches no case of study {study.name!r}; "
                             f"its cases are: {', '.join(names)}")
    chosen = tuple(c for c in study.cases if any(fnmatch.fnmatchcase(c.name, p) for p in patterns))
    return dataclasses.replace(study, cases=chosen)


def plan(study: Study, folder: Path) -> list[dict]:
    """One row per case: name, state, estimated steps and wall time (``--dry-run``)."""
    rows = []
    for case in study.cases:
        est = estimate_case(case.scene, case.scheme)
        rows.append({"name": case.name, "state": case_state(folder / "cases" / case.name), **est})
    return rows


def start_client(scheduler: str | None = None, workers: int | None = None):
    """A dask ``(client, cluster)``: connected to ``scheduler`` (cluster None), or on a new
    LocalCluster of ``workers`` single-threaded processes (default one per core); close both
    when done. :func:`run_study` starts its own unless it is given a client."""
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as err:
            raise OSError(f"cannot reach the dask scheduler at {scheduler!r}: {err}") from None
    # the workers inherit the environment: pin their threads before they start
    os.environ.update(THREAD_ENV)
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                           processes=True, dashboard_address=":0", env=dict(THREAD_ENV))
    return Client(cluster), cluster


def run_study(study: Study, folder: Path, *, scheduler: str | None = None, workers: int | None = None,
              retry_failed: bool = False, progress: bool = True,
              order: str = "longest", client=None) -> list[dict]:
    """Run every case not done yet; return the rows of the results table (every case folder of
    the study folder, also those ``study`` does not select).

    Cases run as ``Client.submit`` tasks in order of their estimated cost: ``order="longest"``
    first (the study ends with the short ones, which balances the workers) or ``"shortest"`` first
    (the most cases finished when the time available is shorter than the study). The bar's ETA is
    the cases' own estimates divided over the workers. With ``client`` (a
    ``dask.distributed.Client``, e.g. of :func:`start_client`) the cases run on it and it is left
    open, so that a caller running a study in stages pays for one cluster only."""
    own = client is None
    if order not in ("longest", "shortest"):
        raise StudyError(f"order = {order!r} must be 'longest' or 'shortest'")
    from dask.distributed import as_completed
    from tqdm import tqdm

    todo = []
    for case in study.cases:
        state = case_state(folder / "cases" / case.name)
        if state == "done" or (state == "failed" and not retry_failed):
            continue
        todo.append((estimate_case(case.scene, case.scheme)["estimated_wall_s"], case))
    todo.sort(key=lambda item: -item[0] if order == "longest" else item[0])
    rows = collect(folder)
    if not todo:
        write_tables(folder, rows)
        return rows
    client, cluster = start_client(scheduler, workers) if own else (client, None)
    try:
        n_workers = max(len(client.scheduler_info().get("workers", {})), 1)
        if progress:
            print(f"study {study.name}: {len(todo)} case(s) on {n_workers} worker(s); "
                  f"dashboard {client.dashboard_link}", file=sys.stderr)
        futures = {client.submit(run_case, str((folder / "cases" / case.name).resolve()), retry_failed,
                                 key=f"{study.name}-{case.name}", pure=False): (est, case)
                   for est, case in todo}
        remaining = sum(est for est, _ in todo)
        failed = done = 0
        bar = tqdm(total=len(todo), unit="case", disable=not progress, file=sys.stderr,
                   mininterval=1.0 if sys.stderr.isatty() else 60.0)
        for future in as_completed(futures):
            est, case = futures[future]
            result = future.result()
            remaining -= est
            if result["state"] == "done":
                done += 1
            else:
                failed += 1
                bar.write(f"case {case.name}: {result['state']}: {result['cause']}")
            running = min(n_workers, len(todo) - done - failed)
            bar.set_postfix(done=done, running=running, failed=failed,
                            est_left=f"{remaining / n_workers / 3600:.2f} h")
            bar.update(1)
            rows = collect(folder)
            write_tables(folder, rows)
        bar.close()
    except KeyboardInterrupt:
        # the workers are killed on the way out (their cases keep their last checkpoint): the
        # cluster's shutdown warnings about it would bury the one line that says so
        import logging
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        raise
    finally:
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
    return rows
