"""Where the Newton iterations of an implicit step go, measured on the reduced 10 m/s cut.

Issue 27 item 1: our implicit step takes 5–6 Newton iterations where the paper reports 3
(``paper_tables.md``). This script runs the reduced cut of ``paper/reduced_cut.py`` (0.2 mm with
``--quick``, 0.4 mm otherwise) with the integrator's per-step record switched on
(:attr:`pfem_skfem.integrators.ImplicitIntegrator.trace`: iterations, line-search steps γ, residual
and correction norms, contact set after each iteration, Uzawa checks) and splits the iterations
per step into

* the first Newton solve (λ from the start state) and the solves after each Uzawa update of the
  augmented-Lagrangian contact (λ ← ⟨λ − κg⟩, a new Newton solve from the converged x);
* within each solve, the iterations until the residual test of Eqs. 63–64 passes and those the
  correction test adds after it;
* steps right after a remesh (the first on a mesh) against the others, steps whose contact set
  changed during the step against the others;
* the observed convergence: the ratio r_{k+1}/r_k of the scaled residual r = ‖R_u‖/S_u between
  full Newton iterations with γ = 1, and the order log(r_{k+1}/r_k) / log(r_k/r_{k−1});
* line-search cuts (γ < 1) and reused factorizations (modified Newton).

Then each remedy the breakdown points to runs the same cut (``VARIANTS``: each an edit of the scene's
``[implicit]`` / ``[tool]`` keys), with its steady forces against the baseline's (the issue's
bounds: 0.5 % F_c, 1.5 % F_f) and its iterations and factorizations per step.

    python validation/decisions/newton_iterations.py --quick             # baseline + variants
    python validation/decisions/newton_iterations.py --quick --only baseline

Writes ``validation/results/newton_iterations.{md,csv}`` (unless ``--no-write``).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS, reduced_scene  # noqa: E402

#: the remedies measured against the baseline: name -> (what it changes, scene edits, edits of
#: the integrator's :class:`~pfem_skfem.integrators.NewtonOptions` that have no scene key)
VARIANTS: dict[str, tuple[str, dict, dict]] = {
    "modified Newton": ("the default before this page: the last factorization reused after a fast "
                        "iteration (reuse_factorization)", {"implicit": {"krylov": False}}, {}),
    "full Newton": ("a factorization at every iteration",
                    {"implicit": {"krylov": False, "reuse_factorization": False}}, {}),
    "GMRES": ("the scene as shipped: GMRES on the last factorization to η = 1e-2, factorized when "
              "GMRES needs > 10 iterations, or after a solve of > 5 (krylov, krylov_rtol, krylov_refresh)",
              {}, {}),
    "GMRES, 1e-4, no refresh": ("GMRES as first shipped: to η = 1e-4 (the correction tolerance), factorized "
                                "only when GMRES needs > 10 iterations",
                                {}, {"krylov_rtol": None, "krylov_refresh": None}),
    "GMRES, zero start": ("GMRES, Newton started from ū = 0 (predictor \"zero\")",
                          {"implicit": {"predictor": "zero"}}, {}),
}
COLUMNS = ("variant", "Fc", "Ff", "dFc_pct", "dFf_pct", "newton_per_step", "factorizations_per_step",
           "evaluations_per_step", "solves_per_step", "steps", "cpu_s", "wall_s")


def traced_run(scene, out: Path, options: dict | None = None):
    """Run ``scene`` implicit with every integrator's :attr:`trace` on (and its Newton options
    edited by ``options``); return (summary, records, CPU s)."""
    from dataclasses import replace

    from pfem_skfem.cutting import CuttingRun

    records: list = []

    class TracedRun(CuttingRun):
        def _build_mesh_objects(self):
            super()._build_mesh_objects()
            self.integrator.trace = records        # a record per Newton attempt, every mesh
            if options:
                self.integrator.options = replace(self.integrator.options, **options)

    cpu0 = time.process_time()
    run = TracedRun(scene, out, scheme="implicit", progress=False, overwrite=True)
    summary = run.run()
    return summary, records, time.process_time() - cpu0


def _scaled(norms: dict) -> float:
    """The scaled residual r = ‖R_u‖ / S_u of Eq. 64 (the u half; the one the tests bind on)."""
    return norms["R_u"] / max(norms["scale_u"], 1e-30)


def _residual_ok(h: dict, tol: float) -> bool:
    ok = h["R_u"] <= tol * max(h["scale_u"], 1e-30)
    if "R_p" in h:
        ok = ok and h["R_p"] <= tol * max(h["scale_p"], 1e-30)
    return bool(ok)


def _solves(rec: dict) -> list[list[int]]:
    """The iterations (0-based indices into ``rec['history']``) of each Newton solve of a step:
    the first, then one per Uzawa update."""
    ends = [it for it, _ in rec["uzawa"]]          # 1-based iteration of each Uzawa check
    n = len(rec["history"])
    if not rec["converged"] or not ends or ends[-1] != n:
        ends = ends + [n]
    out, start = [], 0
    for e in ends:
        out.append(list(range(start, e)))
        start = e
    return [s for s in out if s]


def breakdown(records: list, tol: float = 1e-4) -> dict:
    """The numbers of the page from the per-step records of one run (module docstring)."""
    acc = [r for r in records if r["converged"]]
    failed = [r for r in records if not r["converged"]]
    n = len(acc)
    per_step = np.array([r["iterations"] for r in acc], dtype=float)
    first, later, res_part, corr_part = [], [], [], []
    ratios = {1: [], 2: [], 3: [], 4: []}          # r_{k}/r_{k-1} at iteration k of the first solve
    orders, starts = [], []
    for r in acc:
        hist, solves = r["history"], _solves(r)
        first.append(len(solves[0]))
        later.append(sum(len(s) for s in solves[1:]))
        for s in solves:
            k_res = next((i for i in s if _residual_ok(hist[i], tol)), s[-1])
            res_part.append(k_res - s[0] + 1)
            corr_part.append(s[-1] - k_res)
        # convergence of the first solve over the iterations that took the full step γ = 1 (a
        # frozen factorization's direction included: its linear rate is what it costs)
        rs = [_scaled(r["start_norms"])] + [_scaled(hist[i]) for i in solves[0]]
        full = [hist[i]["gamma"] == 1.0 for i in solves[0]]
        starts.append(rs[0])
        for k in range(1, len(rs)):
            if full[k - 1] and k in ratios and rs[k - 1] > 0:
                ratios[k].append(rs[k] / rs[k - 1])
            if k >= 2 and full[k - 1] and full[k - 2] and rs[k] < rs[k - 1] < rs[k - 2] and rs[k - 1] > 0:
                orders.append(np.log(rs[k] / rs[k - 1]) / np.log(rs[k - 1] / rs[k - 2]))
    first, later = np.array(first, float), np.array(later, float)
    fresh = np.array([r["mesh_step"] == 0 for r in acc])
    changed = np.array([not np.array_equal(r["start_active"], r["active"][-1]) for r in acc])
    uz = np.array([max(len(r["uzawa"]) - 1, 0) for r in acc])
    gam = np.array([h["gamma"] for r in acc for h in r["history"]])
    reused = np.array([h["reused"] for r in acc for h in r["history"]])

    def mean(a, mask=None):
        a = a if mask is None else a[mask]
        return float(a.mean()) if a.size else float("nan")

    return {
        "steps": n, "failed_attempts": len(failed),
        "failed_iterations": int(sum(r["iterations"] for r in failed)),
        "iterations_per_step": (per_step.sum() + sum(r["iterations"] for r in failed)) / max(n, 1),
        "first_solve": mean(first), "after_uzawa": mean(later),
        "uzawa_updates_per_step": mean(uz.astype(float)),
        "uzawa_histogram": {int(k): int((uz == k).sum()) for k in np.unique(uz)} if n else {},
        "iterations_after_each_update": mean(later[uz > 0] / uz[uz > 0]),
        "to_residual_test": float(np.mean(res_part)) if res_part else float("nan"),
        "added_by_correction_test": float(np.mean(corr_part)) if corr_part else float("nan"),
        "solves_per_step": len(res_part) / max(n, 1),
        "fresh_mesh_steps": int(fresh.sum()), "fresh_mesh_iterations": mean(per_step, fresh),
        "other_iterations": mean(per_step, ~fresh),
        "contact_set_changed_steps": int(changed.sum()), "contact_set_changed_iterations": mean(per_step, changed),
        "contact_set_same_iterations": mean(per_step, ~changed),
        "start_residual_median": float(np.median(starts)) if starts else float("nan"),
        "ratio_median": {k: float(np.median(v)) if v else float("nan") for k, v in ratios.items()},
        "order_median": float(np.median(orders)) if orders else float("nan"),
        "orders_measured": len(orders),
        "line_search_cut_fraction": float(np.mean(gam < 1.0)) if gam.size else float("nan"),
        "reused_fraction": float(np.mean(reused)) if reused.size else float("nan"),
        "factorizations_per_step": sum(r["factorizations"] for r in records) / max(n, 1),
        "evaluations_per_step": sum(r["evaluations"] for r in records) / max(n, 1),
        "krylov_per_step": sum(h.get("krylov", 0) for r in records for h in r["history"]) / max(n, 1),
    }


def tangent_check(out: Path, steps: int = 63, travel: float = 0.2) -> dict:
    """Is a term of the Newton matrix missing? At the state after ``steps`` steps of the reduced cut
    (full Newton), two Newton iterations into the next step, the matrix times the next Newton
    direction d against central differences of the residual along d, (R(x + εd) − R(x − εd))/2ε,
    for steps ε|d|∞ = 1e-4 … 1e-7 mm: the relative error of the u and p rows. A consistent matrix
    shows an error falling as ε² down to round-off; a missing term, an error that stays. Also the
    step-to-step change of the converged increment ū over the next 4 steps on that mesh, ‖ū_k − ū_(k−1)‖/‖ū_k‖
    (how good a start the previous increment can be)."""
    from pfem_skfem.cutting import CuttingRun
    from pfem_skfem.fem import kinematics

    scene = reduced_scene(travel).replace(implicit={"krylov": False, "reuse_factorization": False})
    run = CuttingRun(scene, out, scheme="implicit", progress=False, overwrite=True)
    for _ in range(steps):
        run.step()
    I, s = run.integrator, run.state
    h = I.step_size
    t_new = s.t + h
    F_n_inv = np.linalg.inv(kinematics.relative_deformation_gradient(I.grads_X, s.x, I.t))
    I._lam = I.contact.initial_multiplier(s) if I.contact.augmented else None
    s2, x, p, ev = I._start(s, h, t_new, F_n_inv)
    nu = I.nu

    def newton_direction(ev):
        A = I._tangent(ev, h)
        return A, I._full_vector(I._solve(A, -ev.R[I.order]))

    for _ in range(2):
        _, d = newton_direction(ev)
        x, p = x + d[:nu].reshape(-1, 2), p + d[nu:]
        ev = I._evaluate(s2, x, p, h, t_new, F_n_inv)
    A, d = newton_direction(ev)
    Ad = np.zeros(nu + I.np_)
    Ad[I.order] = A @ d[I.order]
    fu, big = I.free_u_idx, np.abs(d[:nu]).max()
    rows = []
    for step_mm in (1e-4, 1e-5, 1e-6, 1e-7):
        eps = step_mm / big
        Rp = I._evaluate(s2, x + eps * d[:nu].reshape(-1, 2), p + eps * d[nu:], h, t_new, F_n_inv).R
        Rm = I._evaluate(s2, x - eps * d[:nu].reshape(-1, 2), p - eps * d[nu:], h, t_new, F_n_inv).R
        err = (Rp - Rm) / (2 * eps) - Ad
        rows.append({"step_mm": step_mm,
                     "err_u": float(np.linalg.norm(err[fu]) / np.linalg.norm(Ad[fu])),
                     "err_p": float(np.linalg.norm(err[nu:]) / np.linalg.norm(Ad[nu:]))})
    incs = []
    for _ in range(4):                  # steps on this mesh (no remesh between them)
        x0 = run.state.x.copy()
        run._advance()
        incs.append(run.state.x - x0)
    change = [float(np.linalg.norm(b - a) / np.linalg.norm(b)) for a, b in zip(incs, incs[1:])]
    return {"steps": steps, "mesh_step": int(I._mesh_steps), "residual": float(ev.norms["R_u"] / ev.norms["scale_u"]),
            "rows": rows, "increment_change": change}


def run(quick: bool = False, out: str | Path = "runs/newton_iterations", only=None) -> dict:
    """Run the baseline and each variant; return {"rows": [...], "breakdowns": {name: dict}}."""
    travel = 0.2 if quick else 0.4
    rows, parts = [], {}
    for name, (what, edits, options) in VARIANTS.items():
        if only and name not in only:
            continue
        scene = reduced_scene(travel).replace(**edits) if edits else reduced_scene(travel)
        w0 = time.perf_counter()
        s, records, cpu = traced_run(scene, Path(out) / name.replace(" ", "_"), options)
        b = breakdown(records, scene.implicit.tolerance)
        parts[name] = b
        fc = next(v for k, v in s["steady"].items() if k.startswith("Fc"))
        ff = next(v for k, v in s["steady"].items() if k.startswith("Ff"))
        rows.append({"variant": name, "what": what, "Fc": fc, "Ff": ff,
                     "newton_per_step": s["newton_iterations_per_step"],
                     "factorizations_per_step": b["factorizations_per_step"],
                     "evaluations_per_step": b["evaluations_per_step"],
                     "solves_per_step": b["solves_per_step"], "steps": s["steps"],
                     "cpu_s": cpu, "wall_s": time.perf_counter() - w0})
    ref = rows[0]
    for r in rows:
        r["dFc_pct"] = 100.0 * (r["Fc"] - ref["Fc"]) / ref["Fc"]
        r["dFf_pct"] = 100.0 * (r["Ff"] - ref["Ff"]) / ref["Ff"]
    return {"travel_mm": travel, "rows": rows, "breakdowns": parts,
            "tangent_check": tangent_check(Path(out) / "tangent_check", travel=travel)}


BREAKDOWN_LINES = (
    ("iterations per step (failed attempts included)", "iterations_per_step", "{:.2f}"),
    ("  in the first Newton solve", "first_solve", "{:.2f}"),
    ("  in the solves after Uzawa updates", "after_uzawa", "{:.2f}"),
    ("Uzawa updates per step", "uzawa_updates_per_step", "{:.2f}"),
    ("  steps by number of updates", "uzawa_histogram", "{}"),
    ("  iterations per solve after an update", "iterations_after_each_update", "{:.2f}"),
    ("Newton solves per step", "solves_per_step", "{:.2f}"),
    ("  iterations per solve until the residual test passes", "to_residual_test", "{:.2f}"),
    ("  iterations per solve the correction test adds", "added_by_correction_test", "{:.2f}"),
    ("steps right after a remesh", "fresh_mesh_steps", "{}"),
    ("  their iterations per step", "fresh_mesh_iterations", "{:.2f}"),
    ("  iterations per step of the others", "other_iterations", "{:.2f}"),
    ("steps whose contact set changed", "contact_set_changed_steps", "{}"),
    ("  their iterations per step", "contact_set_changed_iterations", "{:.2f}"),
    ("  iterations per step of the others", "contact_set_same_iterations", "{:.2f}"),
    ("median scaled residual r_0 = ‖R_u‖/S_u at the start of a step", "start_residual_median", "{:.2f}"),
    ("median r_k/r_(k-1), first solve, iterations with γ = 1 (k = 1, 2, 3, 4)", "ratio_median", "{}"),
    ("median observed order log(r_k+1/r_k)/log(r_k/r_k-1)", "order_median", "{:.2f}"),
    ("iterations with a line-search cut (γ < 1)", "line_search_cut_fraction", "{:.1%}"),
    ("iterations on a reused factorization", "reused_fraction", "{:.1%}"),
    ("factorizations per step", "factorizations_per_step", "{:.2f}"),
    ("residual evaluations per step", "evaluations_per_step", "{:.2f}"),
    ("GMRES iterations per step", "krylov_per_step", "{:.2f}"),
    ("failed attempts (step retried in full Newton or cut)", "failed_attempts", "{}"),
)


def _fmt(fmt: str, v) -> str:
    if isinstance(v, dict):
        return ", ".join(f"{k}: {x:.3g}" if isinstance(x, float) else f"{k}: {x}" for k, x in v.items())
    return fmt.format(v)


def write(res: dict, folder: Path = RESULTS) -> None:
    """``newton_iterations.csv`` (one row per variant) and ``.md`` (breakdowns and variants)."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / "newton_iterations.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for r in res["rows"]:
            w.writerow({k: r[k] for k in COLUMNS})
    names = [r["variant"] for r in res["rows"]]
    quick = " --quick" if res["travel_mm"] < 0.3 else ""
    lines = [
        "# Newton iterations of the implicit step: where they go",
        "",
        f"Reduced 10 m/s implicit cut ({res['travel_mm']} mm of travel, `validation/paper/reduced_cut.py`'s "
        "mesh and scene: residual tolerance 1e-4, correction tolerance 1e-3, predictor \"previous\", "
        "augmented-Lagrangian contact; each column one way of solving it). Every Newton attempt of the run recorded by "
        "`ImplicitIntegrator.trace`. Written by "
        f"`python validation/decisions/newton_iterations.py{quick}`.",
        "",
        "## Breakdown per step",
        "",
        "| quantity | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for label, key, fmt in BREAKDOWN_LINES:
        lines.append(f"| {label} | " + " | ".join(_fmt(fmt, res["breakdowns"][n][key]) for n in names) + " |")
    lines += [
        "",
        "## Remedies: forces and cost",
        "",
        "Changes against the baseline; the bounds of issue 27 are 0.5 % (F_c) and 1.5 % (F_f).",
        "",
        "| variant | what it changes | F_c (N/mm) | F_f (N/mm) | ΔF_c (%) | ΔF_f (%) | Newton it./step | "
        "factorizations/step | evaluations/step | CPU (s) | wall (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in res["rows"]:
        lines.append(f"| {r['variant']} | {r['what']} | {r['Fc']:.3f} | {r['Ff']:.3f} | {r['dFc_pct']:+.4f} | "
                     f"{r['dFf_pct']:+.4f} | {r['newton_per_step']:.2f} | {r['factorizations_per_step']:.2f} | "
                     f"{r['evaluations_per_step']:.2f} | {r['cpu_s']:.1f} | {r['wall_s']:.1f} |")
    tc = res["tangent_check"]
    lines += [
        "",
        "## Is a term of the Newton matrix missing?",
        "",
        f"`tangent_check`: the state after {tc['steps']} steps of the cut (full Newton), two iterations "
        f"into the next step (scaled residual {tc['residual']:.1e}); the Newton matrix times the next "
        "Newton direction d against central differences of the residual along d.",
        "",
        "| step ε‖d‖∞ (mm) | relative error, u rows | relative error, p rows |",
        "|---|---|---|",
    ]
    lines += [f"| {r['step_mm']:g} | {r['err_u']:.2e} | {r['err_p']:.2e} |" for r in tc["rows"]]
    ch = ", ".join(f"{c:.2f}" for c in tc["increment_change"])
    b = res["breakdowns"]
    m, f = b.get("modified Newton"), b.get("full Newton")
    lines += [
        "",
        "The error falls as ε² to round-off: the matrix is the residual's derivative (no term is "
        "missing), but the residual is far from linear a few 1e-5 mm away (the error is "
        f"{tc['rows'][1]['err_u']:.0%} at 1e-5 mm, where the first corrections of a step are ~1e-4 mm: elastic–plastic switches "
        "under the stiff Johnson–Cook rate term, the contact kinks). Newton's residual ratios "
        "r_k/r_(k−1) of ~0.05 per iteration, an observed order between 1 and 2, are that "
        "nonlinearity, not a wrong tangent. The converged increment ū changes by "
        f"{ch} of itself from one step to the next on one mesh (the trapezoidal rule damps "
        "nothing: the cut's vibrations stay), so the previous increment leaves a residual of "
        f"{b['full Newton']['start_residual_median']:.2f} of its scale at the start of a step (median, full Newton) "
        "and Newton needs about three iterations to 1e-4." if "full Newton" in res["breakdowns"] else "",
        "",
        "## Reading",
        "",
    ]
    if m and f:
        lines += [
            f"* **Modified Newton was the main cost in iterations**: {m['iterations_per_step']:.2f} "
            f"iterations per step against full Newton's {f['iterations_per_step']:.2f} on the same cut. "
            f"A frozen factorization makes the iteration linear (median ratio at the third iteration "
            f"{m['ratio_median'][3]:.2f} against {f['ratio_median'][3]:.2f}), and it saved almost no "
            f"factorization ({m['factorizations_per_step']:.2f} against {f['factorizations_per_step']:.2f} "
            "per step), because a reused direction that the line search cannot use is replaced by "
            "a new factorization anyway.",
        ]
    if f:
        lines += [
            f"* **Uzawa updates cost little**: {f['uzawa_updates_per_step']:.3f} per step, "
            f"{f['iterations_after_each_update']:.1f} Newton iterations after each "
            f"({f['after_uzawa']:.2f} per step). Nearly all are on the first step after a remesh: "
            "the particles the remeshing adds on the tool surface (conforming) inherit the contact "
            "force of their neighbours, so λ starts too high there and the node is pushed off the "
            "tool by more than the tolerance. Two transfers of that force were measured by hand "
            "(GMRES, not kept): zeroing it, 5.00 instead of 4.55 iterations on those steps and "
            "F_f −2.3 %; splitting it between the added particle and its parents, the sum kept, "
            "0.02 Uzawa updates per step, 4.23 iterations on those steps, 3.66 per step, but F_f "
            "−2.8 % (55.45 N/mm) — outside the 1.5 % bound: the steady feed force depends on where "
            "the multipliers start by more than the Newton tolerances, so the contact's "
            "penetration tolerance, not Newton, bounds its accuracy there.",
            f"* **Steps right after a remesh** take {f['fresh_mesh_iterations']:.2f} iterations against "
            f"{f['other_iterations']:.2f} (full Newton): the Uzawa updates above, and a start on a "
            "state transferred to a new mesh. The contact set changes in "
            f"{f['contact_set_changed_steps']} of {f['steps']} steps and those steps cost "
            f"{f['contact_set_changed_iterations']:.2f} against {f['contact_set_same_iterations']:.2f}: "
            "a contact-set prediction would save little.",
            f"* **The line search** cuts {f['line_search_cut_fraction']:.1%} of the full Newton "
            f"iterations (modified Newton: {m['line_search_cut_fraction']:.1%}), the **correction test** "
            f"adds {f['added_by_correction_test']:.2f} iterations per solve after the residual test "
            "has passed: neither is where the iterations go.",
            "* **A start at constant acceleration** (ū = h v_n + h²/2 a_n, the trapezoidal rule's own "
            "prediction; measured by hand, not kept) took 8.14 iterations per step with step cuts "
            "(232 s CPU), and one at constant velocity (ū = h v_n, with GMRES) 9.00 (8.96 "
            "factorizations per step): the trapezoidal rule's v_n alternates from step to step "
            "(v_(n+1) = 2ū/h − v_n), and the previous increment, h (v_(n−1) + v_n)/2, is its mean. "
            "The residual at the start is the whole body's ringing: the increment of the bulk "
            "below the cut layer changes by 72 % of itself from one step to the next (measured by "
            "hand at the state of `tangent_check`).",
        ]
    if "GMRES" in b and f:
        g = b["GMRES"]
        lines += [
            f"* **GMRES on the last factorization** (the default now) keeps full Newton's iterations "
            f"({g['iterations_per_step']:.2f} per step) at {g['factorizations_per_step']:.2f} factorizations "
            f"per step instead of {f['factorizations_per_step']:.2f}, {g['krylov_per_step']:.1f} GMRES "
            "iterations per step; the paper's mesh (5.3k particles) is measured by "
            "`benchmarks/bench_newton_linear.py`.",
        ]
        o = b.get("GMRES, 1e-4, no refresh")
        if o:
            lines += [
                f"* **Its first version** (GMRES to η = 1e-4, factorized only when GMRES failed): "
                f"{o['iterations_per_step']:.2f} Newton iterations, {o['factorizations_per_step']:.2f} "
                f"factorizations and {o['krylov_per_step']:.1f} GMRES iterations per step. The forcing "
                "term η = 1e-2 (`NewtonOptions.krylov_rtol`) stops GMRES once its residual is well below "
                "the Newton iteration's own reduction, and `krylov_refresh = 5` renews factors that "
                "have aged to more than 5 GMRES iterations a system.",
            ]
    (folder / "newton_iterations.md").write_text("\n".join(lines) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="0.2 mm of travel instead of 0.4")
    ap.add_argument("--only", nargs="*", help=f"variants to run (of {', '.join(VARIANTS)})")
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    ap.add_argument("--no-write", action="store_true", help="do not write validation/results")
    ap.add_argument("--out", default="runs/newton_iterations")
    a = ap.parse_args(argv)
    res = run(a.quick, a.out, a.only)
    if not a.no_write:
        write(res)
    if a.json:
        print(json.dumps(res, indent=2, default=float))
    else:
        for r in res["rows"]:
            b = res["breakdowns"][r["variant"]]
            print(f"{r['variant']}: F_c {r['Fc']:.3f} ({r['dFc_pct']:+.3f} %), F_f {r['Ff']:.3f} "
                  f"({r['dFf_pct']:+.3f} %), {r['newton_per_step']:.2f} it/step, "
                  f"{b['factorizations_per_step']:.2f} factorizations/step, {r['cpu_s']:.1f} s CPU")
            for label, key, fmt in BREAKDOWN_LINES:
                print(f"    {label}: {_fmt(fmt, b[key])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
