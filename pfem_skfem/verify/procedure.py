"""The procedure of ``pfem-skfem verify``: run mesh levels coarsest first until the error bars are
small enough, the levels are spent or the time is.

1. The levels (:func:`~.levels.plan_levels`): the scene's own mesh the finest (k = N − 1, …, 0), or
   with ``refine`` two coarser, the scene and finer ones (k = 2, 1, 0, −1, …). A level the scene's
   bounds refuse is reported and left out; fewer than two runnable levels is a
   :class:`VerifyError` before any work.
2. The first three levels (the fewest with an observed order) run together as one batch of the
   verification's study (:mod:`pfem_skfem.verify.study`, through the study runner on one dask client), then one
   level at a time. After every batch each requested output is judged (:func:`~.analysis.analyse`).
3. The verification stops when every requested output's bar on the finest level done is below the
   tolerance (with three levels or more: a two-level bar has no observed order behind it), when
   every level is done, when a level fails, or *before* a level whose estimated CPU time would
   take the verification past ``max_hours``: the run model at nominal costs
   (:func:`~pfem_skfem.cutting.planning.estimate`), scaled by what the levels done so far
   measured against the same model, added to the CPU time they spent.
4. The implicit scheme's step check: the finest level done again with twice the steps per mm
   (under the same time rule); its difference enters every bar (:mod:`.analysis`).
5. The recommendation: the cheapest level (CPU s per mm of travel) whose every requested output
   has its bar below the tolerance (:func:`~.analysis.recommend`).

Units: mm, s, N/mm, K; tolerances and bars in percent.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..cutting.planning import estimate
from ..cutting.scene import Scene, SceneError
from ..cutting.study import run_study, select_cases, start_client
from .analysis import OUTPUTS, all_below, analyse, recommend
from .levels import Level, plan_levels
from .study import STEP_FACTOR, case_name, level_row, open_verification

__all__ = ["verify", "VerifyError", "DEFAULT_LEVELS"]

#: levels of a verification unless told: three give an observed order, the fourth checks it
DEFAULT_LEVELS = 4


class VerifyError(ValueError):
    """A verification that cannot start (too few levels within the scene's bounds)."""


def _log(message: str) -> None:
    print(f"pfem-skfem verify: {message}", file=sys.stderr, flush=True)


def _judge(rows: list[dict], keys: list[str], step_diff: dict) -> dict:
    """Each requested output's :class:`~.analysis.OutputResult` over the done levels."""
    done = [r for r in rows if r["state"] == "done"]
    out = {}
    for key in keys:
        used = [r for r in done if r["outputs"].get(key) is not None]
        # the noise of the finest three levels used, as converged_reference.py takes it
        used_fine = sorted(used, key=lambda r: r["h_min_mm"])[:3]
        noise = max([r["noise"].get(key, 0.0) for r in used_fine] or [0.0])
        out[key] = analyse(key, [r["h_min_mm"] for r in used], [r["outputs"][key] for r in used],
                           formal_order=next(o.formal_order for o in OUTPUTS.values() if o.key == key),
                           noise=noise, step_difference=step_diff.get(key, 0.0))
    return out


def _cost_scale(rows: list[dict], estimates: dict) -> float:
    """Measured over estimated CPU time of the done levels (1 before any): the nominal run
    model corrected by this machine and this scene."""
    done = [r for r in rows if r["state"] == "done" and r["cpu_s"] and estimates.get(r["case"])]
    if not done:
        return 1.0
    return sum(r["cpu_s"] for r in done) / sum(estimates[r["case"]] for r in done)


def verify(scene: Scene, out: str | Path, *, tolerance_pct: float = 2.0,
           outputs=("Fc", "Ff", "Tmax", "chip"), levels: int = DEFAULT_LEVELS,
           ratio: float = math.sqrt(2.0), refine: bool = False, scheme: str | None = None,
           workers: int | None = None, scheduler: str | None = None, max_hours: float = 24.0,
           step_check: bool = True, progress: bool = True) -> dict:
    """Verify ``scene``'s mesh (module docstring); return the report (:mod:`.report` writes it).

    Parameters
    ----------
    scene : Scene
        The scene (its mesh is level 0).
    out : str or Path
        The verification's folder (a study folder: resumable).
    tolerance_pct : float
        The error bar wanted (%).
    outputs : sequence of str
        Names of :data:`~.analysis.OUTPUTS` (``Fc``, ``Ff``, ``Tmax``, ``chip``).
    levels : int
        Levels at most (:func:`~.levels.level_ks`).
    ratio : float
        Refinement ratio R > 1 of h_min and the spacings between levels.
    refine : bool
        Levels finer than the scene's too.
    scheme : str, optional
        ``explicit`` or ``implicit`` (default the scene's).
    workers, scheduler
        A LocalCluster of ``workers`` processes, or a running dask scheduler's address.
    max_hours : float
        No level starts whose estimate would take the verification's CPU time past this (h).
    step_check : bool
        The implicit step check (no effect on the explicit scheme, whose step follows the mesh).
    progress : bool
        One line on stderr per level.

    Returns
    -------
    dict
        The report: ``outputs`` (key → verdict), ``levels``, ``refused_levels``, ``not_run``,
        ``step_check``, ``stopped``, ``recommended`` and the settings.

    Raises
    ------
    VerifyError
        Fewer than two levels within the scene's bounds.
    SceneError, StudyError
        The scene with ``scheme`` is refused; the folder holds a changed case.
    """
    out = Path(out)
    scheme = scheme or scene.scheme.name
    scene = scene.replace(scheme={"name": scheme})
    keys = [OUTPUTS[name].key for name in outputs]
    planned = plan_levels(scene, ratio=ratio, levels=levels, refine=refine)
    runnable = [lv for lv in planned if lv.refused is None]
    refused = [{"k": lv.k, "h_min_mm": lv.h_min_mm, "reason": lv.refused}
               for lv in planned if lv.refused is not None]
    if len(runnable) < 2:
        raise VerifyError(f"only {len(runnable)} of the {levels} levels (ratio {ratio:g}) lie within "
                          f"the scene's bounds (" + "; ".join(f"k = {r['k']:+d}: {r['reason']}"
                                                             for r in refused)
                          + "): at least 2 are needed; use a smaller --ratio, or --refine")
    study = open_verification(scene, scheme, runnable, ratio, out)
    names = {lv.k: case_name(scene, scheme, lv) for lv in runnable}
    known = {c.name for c in study.cases}
    assert set(names.values()) <= known, (names, known)   # the study file names them so
    estimates = {}
    for lv in runnable:
        estimates[names[lv.k]] = estimate(lv.scene, scheme).wall_s
    budget = 3600.0 * max_hours
    client = cluster = None
    rows: list[dict] = []
    stopped = None
    not_run = []

    def _run(study, cases: list[str]) -> None:
        nonlocal client, cluster
        from ..cutting.study import case_state

        todo = [c for c in cases if case_state(out / "cases" / c) != "done"]
        if not todo:
            return
        if client is None:
            client, cluster = start_client(scheduler, workers)
        run_study(select_cases(study, todo), out, client=client, progress=False, order="shortest")

    try:
        batches = [runnable[:3]] + [[lv] for lv in runnable[3:]]
        results: dict = {}
        for i, batch in enumerate(batches):
            spent = sum(r["cpu_s"] or 0.0 for r in rows)
            scale = _cost_scale(rows, estimates)
            need = sum(scale * estimates[names[lv.k]] for lv in batch
                       if not _is_done(out, names[lv.k]))
            if spent + need > budget:
                lv = batch[0]
                stopped = (f"before level k = {lv.k:+d} (h_min {lv.h_min_mm:.4g} mm): estimated at "
                           f"{need / 3600:.3g} h of CPU (the run model x {scale:.2g}, what the levels "
                           f"done measured against it) after {spent / 3600:.3g} h spent, it would "
                           f"pass --max-hours {max_hours:g}")
                not_run += [{"k": b.k, "h_min_mm": b.h_min_mm, "reason": "--max-hours"}
                            for bt in batches[i:] for b in bt]
                break
            if progress:
                _log("level(s) " + ", ".join(f"k = {lv.k:+d} (h_min {lv.h_min_mm:.4g} mm)"
                                             for lv in batch) + f": about {need / 60:.2g} min of CPU")
            _run(study, [names[lv.k] for lv in batch])
            rows = [level_row(out, names[lv.k], lv) for lv in runnable
                    if _is_done(out, names[lv.k]) or lv in batch]
            failed = [r for r in rows if r["state"] != "done"]
            if failed:
                r = failed[0]
                stopped = f"level k = {r['k']:+d} (h_min {r['h_min_mm']:.4g} mm) {r['state']}: {r['cause']}"
                not_run += [{"k": b.k, "h_min_mm": b.h_min_mm, "reason": "a level failed"}
                            for bt in batches[i + 1:] for b in bt]
                break
            results = _judge(rows, keys, {})
            if progress:
                _log("; ".join(f"{k} ±{r.error_bar_pct:.3g} % ({r.convergence})"
                               if r.error_bar_pct is not None else f"{k} pending"
                               for k, r in results.items()))
            if len(rows) >= 3 and all_below(results, tolerance_pct):
                stopped = (f"every requested output's error bar is below {tolerance_pct:g} % on the "
                           f"finest level done")
                not_run += [{"k": b.k, "h_min_mm": b.h_min_mm, "reason": "not needed"}
                            for bt in batches[i + 1:] for b in bt]
                break
        else:
            stopped = f"all {len(runnable)} levels within the bounds are done"
        done = [r for r in rows if r["state"] == "done"]
        check = None
        step_diff: dict = {}
        if scheme == "implicit" and step_check and done:
            check, step_diff = _step_check(scene, scheme, runnable, ratio, out, done, keys,
                                           estimates, budget, max_hours, _run, progress)
        results = _judge(rows, keys, step_diff)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    if not stopped:
        stopped = "stopped"
    for r in rows:
        r["error_pct"] = {k: res.bar_at(r["h_min_mm"]) for k, res in results.items()}
    return {"scene": scene.name, "scheme": scheme, "tolerance_pct": tolerance_pct, "ratio": ratio,
            "levels_requested": levels, "refine": refine, "max_hours": max_hours,
            "outputs_requested": keys, "folder": str(out),
            "outputs": {k: r.to_dict() for k, r in results.items()},
            "levels": rows, "refused_levels": refused, "not_run": not_run, "step_check": check,
            "stopped": stopped,
            "recommended": recommend([r for r in rows if r["state"] == "done"], results,
                                     tolerance_pct)}


def _is_done(out: Path, name: str) -> bool:
    from ..cutting.study import case_state

    return case_state(out / "cases" / name) == "done"


def _step_check(scene, scheme, runnable, ratio, out, done, keys, estimates, budget, max_hours,
                run, progress):
    """The finest done level once more with twice the steps per mm: (its record, the
    differences by output)."""
    finest_row = min(done, key=lambda r: r["h_min_mm"])
    level = next(lv for lv in runnable if lv.k == finest_row["k"])
    steps = STEP_FACTOR * scene.implicit.steps_per_mm
    record = {"k": level.k, "h_min_mm": level.h_min_mm, "steps_per_mm": steps,
              "base_steps_per_mm": scene.implicit.steps_per_mm}
    try:
        study = open_verification(scene, scheme, runnable, ratio, out, step_check=level)
    except SceneError as err:        # the bounds of the finer step: none can refuse it, but say so
        return {**record, "state": "refused", "reason": str(err)}, {}
    name = case_name(scene, scheme, level, steps)
    check_scene = study.case(name).scene
    spent = sum(r["cpu_s"] or 0.0 for r in done)
    scale = _cost_scale(done, estimates)
    need = 0.0 if _is_done(out, name) else scale * estimate(check_scene, scheme).wall_s
    if spent + need > budget:
        return {**record, "case": name, "state": "not run",
                "reason": f"estimated at {need / 3600:.3g} h after {spent / 3600:.3g} h spent: it "
                          f"would pass --max-hours {max_hours:g}"}, {}
    if progress:
        _log(f"step check: level k = {level.k:+d} at {steps:g} steps/mm: about {need / 60:.2g} min")
    run(study, [name])
    row = level_row(out, name, level)
    record.update(case=name, state=row["state"], cause=row["cause"], cpu_s=row["cpu_s"],
                  outputs={k: row["outputs"].get(k) for k in keys})
    if row["state"] != "done":
        return record, {}
    diff = {}
    for k in keys:
        a, b = row["outputs"].get(k), finest_row["outputs"].get(k)
        if a is not None and b is not None:
            diff[k] = abs(a - b)
    record["difference"] = diff
    return record, diff
