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

The recommendation is the scheme predicted faster in wall time; where the two are within 25 % of
each other, either. Settings that keep the forces within a tolerance come from the measured trade study
(``validation/results/speed_accuracy.csv``) when it exists; until then the plan says so.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import asdict

from .budget import format_duration
from .run_model import Calibration, predict
from ..scene import Scene, SceneError

__all__ = ["calibrate", "plan", "describe", "CALIBRATION_STEPS"]

#: steps of a calibration segment (after the warm-up step and remesh)
CALIBRATION_STEPS = {"explicit": 300, "implicit": 8}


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


def plan(scene: Scene, *, schemes=("explicit", "implicit"), tolerance: float = 2.0,
         trade_table=None) -> dict:
    """Calibrate and predict each scheme; the recommendation with the numbers behind it.

    Returns a dict (the ``--json`` output): per scheme its calibration and prediction, the
    recommended scheme and why, and the settings advice (from ``trade_table``, the rows of
    ``validation/results/speed_accuracy.csv``, if given)."""
    from ..scene import check_formulation

    out = {"scene": scene.name, "travel_mm": scene.cut.travel_mm,
           "speed_m_s": scene.cut.speed_m_s, "tolerance_pct": tolerance, "schemes": {}}
    for scheme in schemes:
        try:
            check_formulation(scene, scheme)
            cal = calibrate(scene, scheme)
        except SceneError as err:   # a scheme the scene cannot run is reported, not fatal
            out["schemes"][scheme] = {"refused": str(err)}
            continue
        pred = predict(scene, cal)
        out["schemes"][scheme] = {"calibration": asdict(cal), "prediction": asdict(pred)}
    runs = {s: v["prediction"]["wall_s"] for s, v in out["schemes"].items() if "prediction" in v}
    if len(runs) == 2:
        fast, slow = sorted(runs, key=runs.get)
        ratio = runs[slow] / runs[fast]
        out["recommended"] = fast if ratio > 1.25 else "either"
        out["why"] = (f"{fast} is predicted {ratio:.2f}x faster" if ratio > 1.25 else
                      f"the two are predicted within 25 % ({ratio:.2f}x)")
    elif runs:
        out["recommended"] = next(iter(runs))
        out["why"] = "the only scheme the scene can run"
    else:
        out["recommended"], out["why"] = None, "no scheme can run this scene"
    if trade_table:
        ok = [r for r in trade_table if r.get("err_F_c") not in (None, "") and r.get("err_F_f") not in (None, "")
              and abs(float(r["err_F_c"])) * 100 <= tolerance and abs(float(r["err_F_f"])) * 100 <= tolerance]
        out["settings"] = (min(ok, key=lambda r: float(r["cpu_s_per_mm"])) if ok else
                           f"no measured setting keeps F_c and F_f within {tolerance:g} %")
    else:
        out["settings"] = ("no trade study measured yet (validation/results/speed_accuracy.csv): the "
                           "scene's own settings are used; their error bar is in "
                           "validation/results/converged_reference.md")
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
    s = result["settings"]
    lines.append("settings: " + (s if isinstance(s, str) else
                                 f"{s['case']} ({s['knob']} = {s['value']}), {float(s['cpu_s_per_mm']):.0f} s of CPU per mm"))
    return "\n".join(lines)
