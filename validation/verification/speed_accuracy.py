"""Speed against accuracy, measured (issue 15 item 2): the error and the cost of every knob.

Reads a study folder of ``validation/studies/speed_accuracy_10.toml`` (or its ``results.csv``):
each case turns one knob of the reduced 10 m/s cut (mesh level, implicit steps per mm, Newton
tolerance, explicit CFL, remesh cadence, formulation) away from the base case, the mesh level
h_min 0.008 mm with every default. For every case and output (steady F_c and F_f) it gives

* the **error against the converged reference**: the Richardson extrapolation (:mod:`pfem_skfem.verify.richardson`,
  Celik et al. 2008) of the mesh levels of the same scheme, finest three finished; without a
  monotone convergence there is no extrapolation and the finest level stands in (said on the page);
* the **knob's own error**: against the most accurate value of that knob in the study (the finest
  mesh, the most steps, the tightest tolerance, the smallest CFL, the most frequent remesh, the
  mixed element), which separates the knob from the base mesh's error;
* the **cost**: CPU and wall time per mm of tool travel (one single-threaded worker).

It publishes ``validation/results/speed_accuracy.md`` and ``.csv`` and the Pareto plot
``figures/speed_accuracy_pareto.png`` (error in F_c and in F_f against CPU time per mm, one curve
per scheme and knob, the Pareto front of each scheme marked), and names, per scheme, the cheapest
measured case whose F_c and F_f are both within the tolerance (default 2 %) of the converged
reference, in seconds per mm.

Usage::

    pfem-skfem study validation/studies/speed_accuracy_10.toml --order shortest   # hours; resumable
    python validation/verification/speed_accuracy.py runs/speed_accuracy_10 [--tolerance 2] [--no-write]
    python validation/verification/speed_accuracy.py runs/speed_accuracy_10 --previous OLD/results.csv   # + repeatability
"""

from __future__ import annotations

import argparse
import csv
import math
import re
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS  # noqa: E402
from pfem_skfem.cutting.planning.trade import TRADE_TABLE  # noqa: E402

#: knob (the grid key's name in the case name) -> (label, which value is the most accurate, the
#: default value the base case stands for per scheme)
KNOBS = {
    "h_min_mm": ("mesh h_min (mm)", min, {"explicit": 0.008, "implicit": 0.008}),
    "steps_per_mm": ("implicit steps per mm", max, {"implicit": 2500.0}),
    "tolerance": ("Newton tolerance", min, {"implicit": 1e-4}),
    "cfl": ("explicit CFL", min, {"explicit": 0.8}),
    "every_mm": ("remesh every (mm)", min, {"explicit": 0.002, "implicit": 0.002}),
    "formulation": ("formulation", lambda values: "mixed", {"explicit": "mixed", "implicit": "mixed"}),
    # variable mass scaling's target step k, on the mesh level h_min 0.004 mm (issue 28 item 3)
    "mass_scaling_target_step": ("variable mass scaling k (h_min 0.004 mm)", min, {"explicit": 1.0}),
    # uniform mass scaling f on the same level, beside it
    "mass_scaling": ("uniform mass scaling f (h_min 0.004 mm)", min, {"explicit": 1.0}),
}
BASE_LEVEL = 0.008
#: knobs turned on another mesh level than BASE_LEVEL: their base row is that level's case
KNOB_LEVEL = {"mass_scaling_target_step": 0.004, "mass_scaling": 0.004}
OUTPUTS = (("Fc_N_per_mm", "F_c"), ("Ff_N_per_mm", "F_f"))
_NAME = re.compile(r"^(?P<scene>.+?)_(?P<scheme>explicit|implicit)_(?P<knob>[a-z_]+)-(?P<value>.+)$")


def _value(text: str):
    try:
        return float(text)
    except ValueError:
        return text


def read_rows(folder: str | Path) -> list[dict]:
    """The study's rows: rebuilt from its case folders (a study still running is read as far as it
    got), else its ``results.csv``."""
    from pfem_skfem.cutting.study.table import collect, read_table

    folder = Path(folder)
    if (folder / "cases").is_dir():
        return collect(folder)
    if (folder / "results.csv").is_file():
        return read_table(folder / "results.csv")
    if folder.is_file():
        return read_table(folder)
    raise SystemExit(f"speed_accuracy: {str(folder)!r} is neither a study folder nor a results.csv")


#: override prefixes that set how the study's case was run and recorded, not the model a user
#: would copy into a scene (the reduced cut's travel, window, frames, plots)
_RUN_CONTROL = ("cut.", "output.")


def settings_of(scheme: str, overrides) -> str:
    """The scene keys a case sets, as ``"[section] key = value; ..."`` with its scheme first: what a
    user copies into a scene (``pfem-skfem plan`` prints it). ``overrides`` is the study table's
    ``overrides`` cell (``"mesh.h_min_mm=0.008 explicit.cfl=0.3 ..."``)."""
    parts = [f"[scheme] name = {scheme}"]
    for item in re.findall(r"(\w+\.\w+)=(\[[^\]]*\]|\S+)", str(overrides or "")):
        key, value = item
        if not key.startswith(_RUN_CONTROL):
            section, name = key.split(".", 1)
            parts.append(f"[{section}] {name} = {value}")
    return "; ".join(parts)


def cases(rows: list[dict]) -> list[dict]:
    """Finished cases with their scheme, knob and value (the base case once per knob of its scheme,
    at the knob's default), and their cost per mm of travel."""
    out = []
    for r in rows:
        m = _NAME.match(str(r.get("case", "")))
        if not m or r.get("state") != "done" or m["knob"] not in KNOBS:
            continue
        travel = float(r.get("travel_mm") or 0.0)
        if travel <= 0:
            continue
        c = {"case": r["case"], "scheme": m["scheme"], "knob": m["knob"], "value": _value(m["value"]),
             "settings": settings_of(m["scheme"], r.get("overrides")),
             "Fc_N_per_mm": r.get("Fc_N_per_mm"), "Ff_N_per_mm": r.get("Ff_N_per_mm"),
             "cpu_s_per_mm": (r.get("cpu_s") or math.nan) / travel,
             "wall_s_per_mm": (r.get("wall_s") or math.nan) / travel, "steps": r.get("steps")}
        out.append(c)
        if c["knob"] == "h_min_mm":
            for knob, (_, _, defaults) in KNOBS.items():
                level = KNOB_LEVEL.get(knob, BASE_LEVEL)
                if (knob != "h_min_mm" and c["scheme"] in defaults
                        and math.isclose(float(c["value"]), level, rel_tol=1e-6)):
                    out.append({**c, "knob": knob, "value": defaults[c["scheme"]], "base": True})
    return out


def references(cs: list[dict]) -> dict:
    """Per scheme and output: the converged reference (Richardson over the mesh levels) with how it
    was obtained. ``{(scheme, output): {"value", "method", "order", "levels"}}``."""
    from pfem_skfem.verify import richardson

    ref = {}
    for scheme in ("explicit", "implicit"):
        mesh = sorted((c for c in cs if c["scheme"] == scheme and c["knob"] == "h_min_mm"),
                      key=lambda c: float(c["value"]))
        for key, _ in OUTPUTS:
            pts = [(float(c["value"]), c[key]) for c in mesh if c.get(key) is not None]
            if not pts:
                continue
            if len(pts) >= 3:
                h, phi = zip(*pts[:3])   # the finest three finished levels
                res = richardson(list(h), list(phi))
                if res.extrapolated is not None and math.isfinite(res.extrapolated):
                    ref[(scheme, key)] = {"value": float(res.extrapolated), "method": "Richardson",
                                          "order": res.order, "levels": len(pts)}
                    continue
            ref[(scheme, key)] = {"value": float(pts[0][1]), "method": f"finest level h_min {pts[0][0]:g} mm",
                                  "order": None, "levels": len(pts), "finest_h": pts[0][0]}
    return ref


def errors(cs: list[dict], ref: dict) -> list[dict]:
    """Each case with its error against the converged reference and against its knob's most
    accurate value (relative, signed)."""
    best = {}
    for (scheme, knob) in {(c["scheme"], c["knob"]) for c in cs}:
        group = [c for c in cs if c["scheme"] == scheme and c["knob"] == knob]
        pick = KNOBS[knob][1]([c["value"] for c in group])
        best[(scheme, knob)] = next((c for c in group if c["value"] == pick), None)
    out = []
    for c in cs:
        e = dict(c)
        for key, name in OUTPUTS:
            r = ref.get((c["scheme"], key))
            b = best.get((c["scheme"], c["knob"]))
            v = c.get(key)
            e[f"err_{name}"] = (v - r["value"]) / r["value"] if (v is not None and r) else None
            if r and "finest_h" in r and c["knob"] == "h_min_mm" and math.isclose(float(c["value"]), r["finest_h"]):
                # this level is the reference itself (no extrapolation): its error is not known
                e[f"err_{name}"] = None
            e[f"knob_err_{name}"] = ((v - b[key]) / b[key] if (v is not None and b is not None
                                                                and b.get(key)) else None)
        out.append(e)
    return out


def pareto(es: list[dict], scheme: str) -> list[dict]:
    """The cases of ``scheme`` not beaten by another in both cost and the larger of the two force
    errors (distinct cases only: the base case counted once)."""
    pts = [e for e in es if e["scheme"] == scheme and not e.get("base")
           and e["err_F_c"] is not None and e["err_F_f"] is not None]
    worst = lambda e: max(abs(e["err_F_c"]), abs(e["err_F_f"]))  # noqa: E731
    front = [e for e in pts if not any(o["cpu_s_per_mm"] <= e["cpu_s_per_mm"] and worst(o) <= worst(e)
                                       and (o["cpu_s_per_mm"] < e["cpu_s_per_mm"] or worst(o) < worst(e))
                                       for o in pts)]
    return sorted(front, key=lambda e: e["cpu_s_per_mm"])


#: what a user would pick instead (issue 15): Kratos MPM's explicit cut, measured side by side on
#: this machine, single-threaded, adiabatic, 816-3,264 points, s of CPU per mm of tool travel
PEER_S_PER_MM = 34.0
PEER = ("Kratos MPM's explicit cut, measured side by side on this machine single-threaded (issue 15: "
        f"816–3,264 points, adiabatic), {PEER_S_PER_MM:g} s of CPU per mm")


def cheapest_within(es: list[dict], scheme: str, tol: float, outputs=("F_c", "F_f")):
    """The cheapest case of ``scheme`` with |error| ≤ tol for every output of ``outputs``, or None."""
    ok = [e for e in es if e["scheme"] == scheme and not e.get("base")
          and all(e[f"err_{o}"] is not None and abs(e[f"err_{o}"]) <= tol for o in outputs)]
    return min(ok, key=lambda e: e["cpu_s_per_mm"]) if ok else None


def figure(es: list[dict], path: Path) -> None:
    """Error of F_c and F_f against CPU s per mm, one curve per scheme and knob, the front marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), dpi=90)
    colors = {"explicit": "tab:red", "implicit": "tab:blue"}
    markers = dict(zip(KNOBS, "osD^vx*P"))
    for ax, (_, name) in zip(axes, OUTPUTS):
        for scheme in ("explicit", "implicit"):
            for knob in KNOBS:
                pts = sorted((e["cpu_s_per_mm"], abs(e[f"err_{name}"]) * 100) for e in es
                             if e["scheme"] == scheme and e["knob"] == knob and e[f"err_{name}"] is not None)
                if pts:
                    ax.plot(*zip(*pts), marker=markers[knob], ms=4, lw=0.8, color=colors[scheme],
                            label=f"{scheme}: {KNOBS[knob][0]}")
            front = pareto(es, scheme)
            if front:
                ax.plot([e["cpu_s_per_mm"] for e in front], [abs(e[f"err_{name}"]) * 100 for e in front],
                        "k:", lw=1.2)
        ax.set_xscale("log")
        ax.set_xlabel("CPU time per mm of travel (s)")
        ax.set_ylabel(f"|error| of {name} against the converged reference (%)")
        ax.grid(alpha=0.3, which="both")
    axes[1].legend(fontsize=5, ncol=2)
    fig.suptitle("Speed against accuracy, 10 m/s reduced cut (dotted: each scheme's Pareto front)", fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def repeatability(now: list[dict], before: list[dict]) -> list[dict]:
    """The same cases run twice (another revision, another load of the machine), per scheme: how
    many give the same forces to 1e-6 (relative), the largest relative change of F_c and of F_f (and its
    case), and the range of the CPU-time ratio now / before. A perturbation at the level of the
    solver tolerance (an implicit predictor, a summation order) takes a PFEM cut to another
    sequence of remeshed clouds: the force changes are the run-to-run noise of the method, the
    CPU ratios that of the machine."""
    old = {r["case"]: r for r in before if r.get("state") == "done"}
    out = []
    for scheme in ("explicit", "implicit"):
        pairs = [(r, old[r["case"]]) for r in now if r.get("state") == "done" and r.get("scheme") == scheme
                 and r["case"] in old]
        if not pairs:
            continue
        row = {"scheme": scheme, "cases": len(pairs), "same": 0, "ratios": [],
               "revisions": (sorted({str(a.get("revision") or "?")[:7] for a, _ in pairs}),
                             sorted({str(b.get("revision") or "?")[:7] for _, b in pairs}))}
        for key in ("Fc_N_per_mm", "Ff_N_per_mm"):
            worst = max(pairs, key=lambda ab: abs(float(ab[0][key]) / float(ab[1][key]) - 1.0))
            row[key] = (float(worst[0][key]) / float(worst[1][key]) - 1.0, worst[0]["case"])
        row["same"] = sum(all(abs(float(a[k]) / float(b[k]) - 1.0) < 1e-6 for k in ("Fc_N_per_mm", "Ff_N_per_mm"))
                          for a, b in pairs)
        row["ratios"] = sorted(float(a["cpu_s"]) / float(b["cpu_s"]) for a, b in pairs if a.get("cpu_s") and b.get("cpu_s"))
        out.append(row)
    return out


def repeatability_lines(rep: list[dict], source: str) -> list[str]:
    P = ["## Repeatability: the same cases run twice", "",
         f"Against `{source}`: the same study file run at other revisions and under another load of the "
         "shared machine (`repeatability` in this script says what is compared).", "",
         "| scheme | cases | same forces (1e-6) | largest F_c change | largest F_f change | CPU now / before: min, median, max | revisions now / before |",
         "|---|---|---|---|---|---|---|"]
    for r in rep:
        q = r["ratios"]
        med = q[len(q) // 2] if q else None
        cpu = "–" if not q else f"{q[0]:.2f}, {med:.2f}, {q[-1]:.2f}"
        rel = lambda v: f"{100 * v:+.2f} %" if abs(v) >= 1e-4 else f"{v:+.1e}"  # noqa: E731
        P.append(f"| {r['scheme']} | {r['cases']} | {r['same']} | {rel(r['Fc_N_per_mm'][0])} "
                 f"(`{r['Fc_N_per_mm'][1]}`) | {rel(r['Ff_N_per_mm'][0])} (`{r['Ff_N_per_mm'][1]}`) | "
                 f"{cpu} | {', '.join(r['revisions'][0])} / {', '.join(r['revisions'][1])} |")
    P += ["", "A force change here is the noise floor of a single run: an error below it is not resolved. A CPU "
          "ratio away from 1 on a step that gives the same forces (the explicit scheme's) is the load "
          "of the machine: the cost columns above are one measurement each.", ""]
    return P


def converged_lines(path: Path) -> list[str]:
    """The converged references of the paper's cuts (``converged_reference.csv``, written by
    ``converged_reference.py``): per speed, scheme and output, the value on the paper's mesh with
    its error bar, how the levels converge, the observed order and the extrapolated value; [] if
    the table is not there."""
    from common import paper_mesh_rows

    rows = paper_mesh_rows(path)
    if not rows:
        return []
    labels = {"Fc_N_per_mm": "F_c", "Ff_N_per_mm": "F_f", "max_temperature_K": "T_max",
              "chip_thickness_mm": "chip thickness"}
    out = ["## Converged references of the paper's cuts", "",
           "The yardstick of every comparison with the paper: on the paper's mesh (h_min 0.004 mm, "
           "initial spacing 0.025 mm), each output with its mesh error bar from the mesh studies "
           "`validation/studies/mesh_convergence_*.toml` (`python validation/verification/converged_reference.py`; "
           "every level, the travel and the window are in [converged_reference.md](converged_reference.md)). "
           "Without a monotone convergence no extrapolation is claimed and the bar is the spread of "
           "the finest three levels.", "",
           "| speed (m/s) | scheme | output | paper's mesh ± error bar | convergence | order | "
           "extrapolated | levels | paper |", "|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["speed_m_s"], r["scheme"], list(labels).index(r["output"])
                                         if r["output"] in labels else 9)):
        v, bar, order, ext = r["value"], r["error_bar"], r["order"], r["extrapolated"]
        paper = "–" if r["paper_value"] is None else f"{r['paper_value']:g}"
        digits = 4 if r["output"] == "chip_thickness_mm" else 1
        cell = ("–" if v is None else f"{v:.{digits}f}" + ("" if bar is None else
                f" ± {bar:.{digits}f} ({100 * bar / abs(v):.1f} %)"))
        out.append(f"| {r['speed_m_s']:g} | {r['scheme']} | {labels.get(r['output'], r['output'])} "
                   f"({r['unit']}) | {cell if r['state'] == 'done' else r['state']} | {r['convergence'] or '–'} | "
                   f"{'–' if order is None else f'{order:.2f}'} | "
                   f"{'–' if ext is None else f'{ext:.{digits}f}'} | {r['levels_done']} | {paper} |")
    return out + [""]


def slow_lines(best_csv: Path, converged_csv: Path, best10: dict | None) -> list[str]:
    """The section of the cheapest explicit 10 m/s setting run at 1 m/s
    (``validation/studies/best_setting_1.toml``, its table ``best_csv``), judged against the 1 m/s
    converged values of ``converged_csv`` (``converged_reference.py``'s table, study
    ``mesh_convergence_1``, explicit: the extrapolation where one is claimed, else every level's
    range); empty without both tables."""
    if not (best_csv.is_file() and converged_csv.is_file()):
        return []
    with open(best_csv, newline="") as fh:
        runs = [r for r in csv.DictReader(fh) if r.get("state") == "done"]
    with open(converged_csv, newline="") as fh:
        conv = [r for r in csv.DictReader(fh) if r["study"] == "mesh_convergence_1" and r["scheme"] == "explicit"]
    if not runs or not conv:
        return []
    P = ["## At 1 m/s: the cheapest explicit 10 m/s setting", "",
         "The setting above run at 1 m/s over the travel and window of the 1 m/s mesh-convergence study "
         "(`pfem-skfem study validation/studies/best_setting_1.toml`; 0.5 mm, window 0.25–0.5 mm), beside that "
         "study's explicit levels (`converged_reference.md`, 1 m/s).", "",
         "| case | output | value (N/mm) | 1 m/s converged (explicit) | error | CPU s/mm | steps |",
         "|---|---|---|---|---|---|---|"]
    for r in runs:
        travel = float(r["travel_mm"])
        for key, name in OUTPUTS:
            rows = [c for c in conv if c["output"] == key and c["value"]]
            ext = next((float(c["extrapolated"]) for c in rows if c.get("extrapolated")), None)
            vals = [float(c["value"]) for c in rows]
            v = float(r[key])
            if ext is not None:
                ref_txt, err = f"{ext:.1f} (extrapolated)", f"{100 * (v - ext) / ext:+.2f} %"
            else:
                lo, hi = min(vals), max(vals)
                ref_txt = f"{lo:.1f}–{hi:.1f} (levels; none extrapolated)"
                err = (f"{100 * (v - hi) / hi:+.2f} % above the highest" if v > hi else
                       f"{100 * (v - lo) / lo:+.2f} % below the lowest" if v < lo else "within the levels")
            P.append(f"| `{r['case']}` | {name} | {v:.1f} | {ref_txt} | {err} | "
                     f"{float(r['cpu_s']) / travel:.0f} | {r['steps']} |")
    if best10 is not None:
        r = runs[0]
        P += ["", f"At 10 m/s the same setting costs {best10['cpu_s_per_mm']:.0f} s of CPU per mm; at 1 m/s "
              f"{float(r['cpu_s']) / float(r['travel_mm']):.0f} s, for "
              f"{float(r['steps']) / float(r['travel_mm']):.0f} steps per mm (the explicit step does not grow "
              "with the slower tool, the remeshing per mm stays the same)."]
    return P + [""]


def page(es: list[dict], ref: dict, tol: float, source: str, counts: tuple[int, int] | None = None,
         repeat: list[str] | None = None, converged: list[str] | None = None,
         slow: list[str] | None = None) -> str:
    pct = lambda v: "–" if v is None else f"{100 * v:+.2f} %"  # noqa: E731
    num = lambda v, d=1: "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{d}f}"  # noqa: E731
    P = ["# Speed against accuracy: the 10 m/s cut", "",
         f"Generated by `python validation/verification/speed_accuracy.py {source}` from the study "
         "`validation/studies/speed_accuracy_10.toml` (the reduced cut, 0.4 mm, steady window 0.2–0.4 mm; "
         "each case turns one knob from the base case, mesh h_min 0.008 mm with every default). Errors are "
         "signed and relative; cost is CPU time of one single-threaded worker per mm of tool travel."
         + (f" **{counts[0]} of the study's {counts[1]} cases are finished**; the others are not in the tables, and a "
            "reference from fewer than the five mesh levels is only as good as its coarse levels."
            if counts and counts[0] < counts[1] else ""), "",
         *(converged or []),
         "## Converged reference of the trade study's cut", "",
         "The Richardson extrapolation of the trade study's own mesh levels (the 0.4 mm cut): the "
         "reference of every error below.", "", "| scheme | output | reference (N/mm) | from | observed order | mesh levels |",
         "|---|---|---|---|---|---|"]
    for (scheme, key), r in sorted(ref.items()):
        P.append(f"| {scheme} | {key} | {r['value']:.2f} | {r['method']} | {num(r['order'], 2)} | {r['levels']} |")
    if not ref:
        P.append("| – | – | pending | – | – | – |")
    for scheme in ("explicit", "implicit"):
        rows = [e for e in es if e["scheme"] == scheme]
        if not rows:
            continue
        P += ["", f"## {scheme.capitalize()}", "",
              "| knob | value | F_c (N/mm) | error | knob's own | F_f (N/mm) | error | knob's own | CPU s/mm | steps |",
              "|---|---|---|---|---|---|---|---|---|---|"]
        for e in sorted(rows, key=lambda e: (list(KNOBS).index(e["knob"]),
                                                  (0, float(e["value"]), "") if isinstance(e["value"], (int, float))
                                                  else (1, 0.0, str(e["value"])))):
            base = " (base)" if e.get("base") else ""
            P.append(f"| {KNOBS[e['knob']][0]} | {e['value']}{base} | {num(e['Fc_N_per_mm'])} | {pct(e['err_F_c'])} | "
                     f"{pct(e['knob_err_F_c'])} | {num(e['Ff_N_per_mm'])} | {pct(e['err_F_f'])} | "
                     f"{pct(e['knob_err_F_f'])} | {num(e['cpu_s_per_mm'], 0)} | {e['steps']} |")
    P += ["", f"## The cheapest measured settings within {100 * tol:g} % of the converged reference", ""]
    for scheme in ("explicit", "implicit"):
        best = cheapest_within(es, scheme, tol)
        P.append(f"- {scheme}: " + ("none of the measured cases" if best is None else
                 f"`{best['case']}` ({KNOBS[best['knob']][0]} = {best['value']}), F_c {pct(best['err_F_c'])}, "
                 f"F_f {pct(best['err_F_f'])}, {best['cpu_s_per_mm']:.0f} s of CPU per mm"))
    P += ["", f"For one output alone (the other may be off by more than {100 * tol:g} %):", ""]
    for outputs in (("F_c",), ("F_f",)):
        for scheme in ("explicit", "implicit"):
            best = cheapest_within(es, scheme, tol, outputs)
            P.append(f"- {outputs[0]}, {scheme}: " + ("none of the measured cases" if best is None else
                     f"`{best['case']}` ({KNOBS[best['knob']][0]} = {best['value']}), F_c {pct(best['err_F_c'])}, "
                     f"F_f {pct(best['err_F_f'])}, {best['cpu_s_per_mm']:.0f} s of CPU per mm "
                     f"({best['cpu_s_per_mm'] / PEER_S_PER_MM:.1f}× the peer's {PEER_S_PER_MM:g} s/mm)"))
    P += ["", f"The peer: {PEER}."]
    if slow:
        P += [""] + slow
    P += ["", "![Pareto](figures/speed_accuracy_pareto.png)", ""]
    if repeat:
        P += repeat
    return "\n".join(P) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", help="study folder (or its results.csv)")
    ap.add_argument("--tolerance", type=float, default=2.0, help="percent (default 2)")
    ap.add_argument("--out-dir", default=str(RESULTS))
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--converged", metavar="CSV", default=str(RESULTS / "converged_reference.csv"),
                    help="the converged references of the paper's cuts (converged_reference.py's table; "
                         "default %(default)s)")
    ap.add_argument("--best-slow", metavar="CSV", default=str(RESULTS / "studies" / "best_setting_1.csv"),
                    help="the cheapest explicit setting run at 1 m/s (validation/studies/best_setting_1.toml's "
                         "table; default %(default)s): adds its section")
    ap.add_argument("--previous", metavar="STUDY",
                    help="the same study run before (folder or results.csv): adds the repeatability table")
    args = ap.parse_args(argv)
    rows = read_rows(args.study)
    cs = cases(rows)
    ref = references(cs)
    es = errors(cs, ref)
    counts = (sum(r.get("state") == "done" for r in rows), len(rows))
    repeat = (repeatability_lines(repeatability(rows, read_rows(args.previous)), args.previous)
              if args.previous else None)
    slow = slow_lines(Path(args.best_slow), Path(args.converged), cheapest_within(es, "explicit", args.tolerance / 100.0))
    text = page(es, ref, args.tolerance / 100.0, args.study + (f" --previous {args.previous}" if args.previous else ""),
                counts, repeat, converged_lines(Path(args.converged)), slow)
    if not args.no_write:
        out = Path(args.out_dir)
        figure(es, out / "figures" / "speed_accuracy_pareto.png")
        (out / "speed_accuracy.md").write_text(text)
        cols = ["case", "scheme", "knob", "value", "Fc_N_per_mm", "Ff_N_per_mm", "err_F_c", "err_F_f",
                "knob_err_F_c", "knob_err_F_f", "cpu_s_per_mm", "wall_s_per_mm", "steps", "settings"]
        # the page's table, and its copy shipped with the package for `pfem-skfem plan` (a wheel
        # has no validation/ folder): the same bytes, tests/test_plan.py holds them equal
        for path in (out / "speed_accuracy.csv",) + ((TRADE_TABLE,) if out.resolve() == Path(RESULTS).resolve() else ()):
            with open(path, "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
                w.writeheader()
                w.writerows(e for e in es if not e.get("base"))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
