"""``pfem-skfem plan``: the cost of a whole run of each scheme, predicted from seconds of it.

Two short calibration segments on the scene itself, one per scheme, measure what this machine
pays per step and per remesh on the scene's initial cloud; the run model of
:mod:`~pfem_skfem.cutting.planning.run_model` (how a cut grows: steps, particles, cost per step and per
remesh, with where its constants come from) turns them into the CPU time of the whole run, and
the wall time is that CPU time at the calibration's own ratio of wall to CPU time (a
single-threaded run on a loaded machine waits for its core: above 1; BLAS or numba threads on
free cores: below 1).

The step and the remesh costs are medians (of three chunks of the segment, of the timed remeshes),
after an untimed warm-up step and remesh: a kernel compiled inside the segment (on a fresh
install, the first remesh takes seconds) would otherwise be paid by every step. The calibration
times its remeshes apart (and forces one at its end, so there is always one to time). Folded into
the step cost, as it was first, the remeshes of a calibration segment (on the initial mesh a
remesh interval is a few hundred explicit steps, against thousands in the refined cut) were
multiplied by every step of the run: 1.5-2.5x too much explicit CPU time on the paper's Table 5
runs (``validation/results/plan_check.md``).

The calibration is repeated (:data:`REPEATS` rounds, in the order explicit, implicit, implicit,
explicit, so that a load that rises or falls during the plan weighs on both schemes alike), and
each scheme's prediction is given with the range of its rounds. The recommendation is the scheme
predicted faster in wall time only when every pairing of the rounds says it is faster by more than
:data:`MARGIN` (the run model alone is off by up to 20 % on scenes it was not built on,
``validation/results/plan_unseen.md``); otherwise "either", with the range of the ratio. One
calibration on a loaded machine had recommended implicit 1.37x, explicit 1.53x and "either" in
turn on the same scene: a recommendation now holds only when the measured spread cannot flip it.

Settings that keep the forces within a tolerance come from the measured trade study, shipped with
the package (:mod:`.trade`), as scene keys and values; the plan says which cut they were measured
on. The mesh the scene itself needs comes from the error model learnt from the verified scenes
(:mod:`.error_model`), which says when the scene lies outside them and sends it to ``pfem-skfem
verify``.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from dataclasses import asdict

from .budget import format_duration
from .error_model import mesh_for_tolerance
from .run_model import Calibration, predict
from .trade import TRADE_SCENE, cheapest_within, read_trade_table
from ..scene import Scene, SceneError

__all__ = ["calibrate", "plan", "describe", "recommendation", "CALIBRATION_STEPS", "MARGIN",
           "REPEATS"]

#: steps of a calibration segment (after the warm-up step and remesh)
CALIBRATION_STEPS = {"explicit": 300, "implicit": 8}
#: rounds of calibration of each scheme (module docstring)
REPEATS = 2
#: a scheme is recommended only when predicted faster by more than this factor in every pairing
#: of the rounds: the run model's own error on unseen scenes is up to 20 % per scheme
MARGIN = 1.25


def calibrate(scene: Scene, scheme: str, steps: int | None = None) -> Calibration:
    """Run ``steps`` steps (default :data:`CALIBRATION_STEPS`) of ``scene`` with ``scheme`` in a
    temporary folder, after a warm-up step and remesh, and measure them and the remeshes apart
    (process CPU time; module docstring)."""
    from ..run import CuttingRun

    n = CALIBRATION_STEPS[scheme] if steps is None else int(steps)
    scene = scene.replace(output={"plots": False})
    cpu_all = time.process_time()
    with tempfile.TemporaryDirectory(prefix="pfem-plan-") as tmp:
        run = CuttingRun(scene, f"{tmp}/run", scheme=scheme, progress=False)
        # warm-up, untimed: a step and a remesh compile (or load from numba's cache) the kernels
        # of both; on a fresh install the first remesh alone takes seconds
        run.step()
        run.remesh()
        remesh = run.remesh
        remesh_cpu = []

        def timed_remesh():
            c0 = time.process_time()
            remesh()
            remesh_cpu.append(time.process_time() - c0)
        run.remesh = timed_remesh
        # the step cost is the median over chunks of the segment (a kernel first called later,
        # e.g. at the first tool contact, compiles inside one chunk only)
        chunks = min(n, 3)
        t0, chunk_cost, done = run.state.t, [], 0
        wall0, cpu0 = time.perf_counter(), time.process_time()
        for k in range(chunks):
            m = (n * (k + 1)) // chunks - done
            c0, r0 = time.process_time(), sum(remesh_cpu)
            for _ in range(m):
                run.step()
            chunk_cost.append((time.process_time() - c0 - (sum(remesh_cpu) - r0)) / m)
            done += m
        wall_per_cpu = (time.perf_counter() - wall0) / max(time.process_time() - cpu0, 1e-9)
        particles, dt = run.state.x.shape[0], (run.state.t - t0) / n
        run.remesh()                      # one more, so that a remesh is always timed
    return Calibration(scheme, n, particles, float(sorted(chunk_cost)[len(chunk_cost) // 2]), dt,
                       time.process_time() - cpu_all, float(sorted(remesh_cpu)[len(remesh_cpu) // 2]),
                       len(remesh_cpu), wall_per_cpu)


def recommendation(walls: dict[str, list[float]], margin: float = MARGIN) -> dict:
    """The scheme to recommend from the predicted wall times of each scheme's rounds.

    Parameters
    ----------
    walls : dict of str -> list of float
        Predicted wall time of the whole run, s, per scheme and calibration round.
    margin : float
        Factor (> 1) by which a scheme must be faster in every pairing of the rounds.

    Returns
    -------
    dict
        ``recommended`` (a scheme, ``"either"`` or None), ``why`` (words), ``ratio`` (slower over
        faster median), ``ratio_range`` ([least, greatest] over the pairings of the rounds).

    Examples
    --------
    >>> recommendation({"explicit": [10.0, 12.0], "implicit": [30.0, 33.0]})["recommended"]
    'explicit'
    >>> recommendation({"explicit": [10.0, 14.0], "implicit": [15.0, 16.0]})["recommended"]
    'either'
    """
    if len(walls) == 1:
        return {"recommended": next(iter(walls)), "why": "the only scheme the scene can run",
                "ratio": None, "ratio_range": None}
    if not walls:
        return {"recommended": None, "why": "no scheme can run this scene", "ratio": None,
                "ratio_range": None}
    median = {s: statistics.median(w) for s, w in walls.items()}
    fast, slow = sorted(median, key=median.get)
    ratio = median[slow] / median[fast]
    lo, hi = min(walls[slow]) / max(walls[fast]), max(walls[slow]) / min(walls[fast])
    if lo > margin:
        why = (f"{fast} is predicted {ratio:.2f}x faster ({lo:.2f}-{hi:.2f}x over the "
               f"calibration rounds, all above the margin {margin:g}x)")
        return {"recommended": fast, "why": why, "ratio": ratio, "ratio_range": [lo, hi]}
    why = (f"{fast} is predicted {ratio:.2f}x faster, but the rounds span {lo:.2f}-{hi:.2f}x, "
           f"not all above the margin {margin:g}x: the two cost about the same here")
    return {"recommended": "either", "why": why, "ratio": ratio, "ratio_range": [lo, hi]}


def _settings(row: dict | None, tolerance: float) -> dict | str:
    """A trade-table row as scene keys and values (or why there is none)."""
    if row is None:
        return f"no measured setting keeps F_c and F_f within {tolerance:g} %"
    keys = {}
    for item in str(row.get("settings") or "").split(";"):
        if "=" in item:
            where, value = item.split("=", 1)
            keys[where.strip()] = value.strip()
    return {"keys": keys, "cpu_s_per_mm": float(row["cpu_s_per_mm"]),
            "error_pct": {"F_c": 100 * float(row["err_F_c"]), "F_f": 100 * float(row["err_F_f"])}}


def plan(scene: Scene, *, schemes=("explicit", "implicit"), tolerance: float = 2.0,
         trade_table="shipped", repeats: int = REPEATS) -> dict:
    """Calibrate and predict each scheme; the recommendation with the numbers behind it.

    Parameters
    ----------
    scene : Scene
        The scene to plan.
    schemes : sequence of str
        The schemes to calibrate.
    tolerance : float
        Error allowed in F_c and F_f against the converged reference, % (> 0).
    trade_table : list of dict, "shipped" or None
        The rows of the speed-accuracy table (:mod:`.trade`); "shipped": the package's own.
    repeats : int
        Calibration rounds of each scheme (>= 1; module docstring).

    Returns
    -------
    dict
        The ``--json`` output: per scheme its calibrations (one per round) and the prediction of
        the median round with the range of the rounds' wall times (s), the recommended scheme,
        why, the ratio and its range, and per scheme the cheapest measured settings within the
        tolerance as scene keys and values.
    """
    from ..scene import check_formulation

    if repeats < 1:
        raise ValueError(f"repeats = {repeats} must be >= 1")
    out = {"scene": scene.name, "travel_mm": scene.cut.travel_mm,
           "speed_m_s": scene.cut.speed_m_s, "scene_h_min_mm": scene.mesh.h_min_mm,
           "tolerance_pct": tolerance, "schemes": {}}
    runnable = []
    for scheme in schemes:
        try:
            check_formulation(scene, scheme)
            runnable.append(scheme)
        except SceneError as err:   # a scheme the scene cannot run is reported, not fatal
            out["schemes"][scheme] = {"refused": str(err)}
    # ABBA...: each round alternates the order, so a load that drifts weighs on both alike
    rounds: dict[str, list[Calibration]] = {s: [] for s in runnable}
    for k in range(repeats):
        for scheme in (runnable if k % 2 == 0 else runnable[::-1]):
            rounds[scheme].append(calibrate(scene, scheme))
    walls = {}
    for scheme, cals in rounds.items():
        preds = [predict(scene, c) for c in cals]
        order = sorted(range(len(preds)), key=lambda i: preds[i].wall_s)
        mid = order[(len(order) - 1) // 2]
        walls[scheme] = [p.wall_s for p in preds]
        out["schemes"][scheme] = {
            "calibration": asdict(cals[mid]), "prediction": asdict(preds[mid]),
            "rounds": [{"cpu_s_per_step": c.cpu_s_per_step, "wall_per_cpu": c.wall_per_cpu,
                        "wall_s": p.wall_s, "cpu_s": p.cpu_s} for c, p in zip(cals, preds)],
            "wall_s_range": [min(walls[scheme]), max(walls[scheme])]}
    out.update(recommendation(walls))
    rows = read_trade_table() if isinstance(trade_table, str) and trade_table == "shipped" else trade_table
    if rows:
        out["settings"] = {s: _settings(cheapest_within(rows, tolerance, s), tolerance)
                           for s in runnable}
        out["settings_measured_on"] = TRADE_SCENE
    else:
        out["settings"] = ("no trade study measured: the scene's own settings are used; "
                           "`pfem-skfem verify SCENE` measures their error bar")
    # the mesh this scene needs, by the error model learnt from the verified scenes
    out["mesh"] = mesh_for_tolerance(scene, tolerance)
    return out


def describe(result: dict) -> str:
    """The plan in words, with its numbers."""
    lines = [f"plan for {result['scene']}: {result['travel_mm']:g} mm at {result['speed_m_s']:g} m/s"]
    for scheme, v in result["schemes"].items():
        if "refused" in v:
            lines.append(f"  {scheme:9s} refused: {v['refused']}")
            continue
        c, p = v["calibration"], v["prediction"]
        lines.append(f"  {scheme:9s} calibration {c['steps']} steps on {c['particles']} particles: "
                     f"{1e3 * c['cpu_s_per_step']:.3g} ms/step, {1e3 * c['cpu_s_per_remesh']:.3g} ms/remesh "
                     f"({c['cpu_s']:.1f} s)")
        lines.append(f"  {'':9s} predicted {p['steps']} steps of {p['dt_s']:.3g} s, {p['particles_mean']:.0f} "
                     f"particles on average ({p['particles_end']:.0f} at the end), {1e3 * p['cpu_s_per_step']:.3g} "
                     f"ms/step and {p['remeshes']} remeshes: {format_duration(p['wall_s'])} of wall time, "
                     f"{format_duration(p['cpu_s'])} of CPU (wall/CPU {c['wall_per_cpu']:.2f} in the calibration)")
    lines.append(f"recommended: {result['recommended']} ({result['why']})")
    mesh = result.get("mesh")
    if mesh is not None:
        if mesh["h_min_mm"] is None:
            lines.append(f"mesh: {'; '.join(mesh['outside'])}: {mesh['advice']}")
        else:
            parts = ", ".join(f"{o.split('_')[0]} {v['h_min_mm']:.3g} mm (the bound at the "
                              f"scene's h_min {result['scene_h_min_mm']:g} mm: "
                              f"{v['bound_pct_at_scene']:.2g} %)"
                              for o, v in mesh["per_output"].items())
            lines.append(f"mesh: h_min at most {mesh['h_min_mm']:.3g} mm for F_c and F_f within "
                         f"{result['tolerance_pct']:g} % by the error model ({parts}); "
                         f"{mesh['advice']}")
            lines.extend(f"  outside: {why}" for why in mesh["outside"])
    settings = result["settings"]
    if isinstance(settings, str):
        lines.append("settings: " + settings)
        return "\n".join(lines)
    lines.append(f"settings within {result['tolerance_pct']:g} % in F_c and F_f, as measured on "
                 f"{result['settings_measured_on']}:")
    for scheme, s in settings.items():
        if isinstance(s, str):
            lines.append(f"  {scheme:9s} {s}")
            continue
        lines.append(f"  {scheme:9s} {s['cpu_s_per_mm']:.0f} s of CPU per mm of travel there "
                     f"(F_c {s['error_pct']['F_c']:+.1f} %, F_f {s['error_pct']['F_f']:+.1f} %):")
        lines.extend(f"  {'':9s}   {where} = {value}" for where, value in s["keys"].items())
    return "\n".join(lines)
