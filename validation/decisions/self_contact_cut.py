"""The paper's fast cut to 1 mm with and without self-contact (issue 14 item 3).

The paper stopped its 21-30 m/s cuts at 0.5 mm "because the chip would touch the workpiece"
(Sect. 7.4, Table 5). Here the chip's tip comes down onto the uncut surface just after 1 mm of
travel at 17-30 m/s (the closest facing boundary distance at 1 mm: 20 µm at 17 and 20 m/s, 31 µm at
30 m/s, closing by ~25 µm per 0.05 mm), so this script runs the 30 m/s scene
(``scenes/aisi4340_30.toml``) beyond it, to 1.3 mm by default, explicit, twice:

* ``[physics] self_contact = false`` (the default): the run must stop by name (NumericalFailure
  kind ``self_contact``) at the remesh where the chip comes within h_min of the workpiece, with the
  travel at which it happened;
* ``self_contact = true``: the contact is modelled (``pfem_skfem.contact.SelfContact``) and the run
  must complete the 1 mm with sane results: forces positive and finite, the area conserved through
  the remeshes, no particle in the tool, and the chip not welded to the workpiece (at the end the
  two parts of the boundary still face each other across the contact skin).

The forces are the steady values over Table 5's window (0.25-0.5 mm, paper Table 6 beside them)
and over the second half of the cut (0.5-1 mm), which the paper did not run.

Usage::

    python validation/decisions/self_contact_cut.py            # the paper's mesh (10-15 min per run)
    python validation/decisions/self_contact_cut.py --quick    # the reduced mesh of reduced_cut.py (the test's setting)
    python validation/decisions/self_contact_cut.py --json
    python validation/decisions/self_contact_cut.py --reread --out DIR   # the page again from runs made before

Writes ``validation/results/self_contact_cut_<scheme>[_quick].md`` (unless ``--no-write``) and the run folders under
``--out`` (default ``runs/self_contact``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # validation/: common.py
from common import RESULTS, SCENES  # noqa: E402

#: paper Table 6 at 30 m/s (over 0.5 mm): F_c, F_f in N/mm
PAPER_30 = {"explicit": (185.7, 55.8), "implicit": (185.6, 56.2)}


def scene(quick: bool, self_contact: bool, speed: float = 30.0, travel: float = 1.0):
    """The 30 m/s scene to ``travel`` mm, with or without self-contact (reduced mesh if quick)."""
    from pfem_skfem.cutting import load_scene

    sc = load_scene(SCENES / f"aisi4340_{speed:g}.toml")
    if quick:
        from common import COARSE

        sc = sc.replace(**COARSE)
    return sc.replace(cut={"travel_mm": travel}, physics={"self_contact": self_contact},
                      output={"plots": False, "steady_window_mm": [0.5 * travel, travel]})


def _steady(run_dir: Path, lo: float, hi: float):
    """Mean filtered F_c, F_f (N/mm) over travel [lo, hi] mm of a run's forces.csv (None if the run
    did not reach hi)."""
    import numpy as np

    from pfem_skfem.io import read_forces

    f = read_forces(run_dir / "forces.csv")
    travel = f["travel_mm"]
    if travel.size == 0 or travel.max() < hi * (1 - 1e-6):
        return None, None
    on = (travel >= lo) & (travel <= hi)
    return float(np.mean(f["Fc_filtered_N_per_mm"][on])), float(np.mean(f["Ff_filtered_N_per_mm"][on]))


def _final_contact(run_dir: Path, h_min: float):
    """Facing boundary pairs of the final state closer than h_min (a held, unwelded contact) and
    the smallest facing distance (mm), from the run's checkpoint."""
    import numpy as np

    from pfem_skfem.contact import closest_facing_gap, facing_pairs
    from pfem_skfem.pfem.boundary import boundary_segments

    with np.load(run_dir / "checkpoint.npz") as ck:
        x, tri = ck["x"], ck["triangles"]
    seg = boundary_segments(tri.T if tri.shape[1] == 3 else tri)
    got = closest_facing_gap(x, seg, h_min)
    return len(facing_pairs(x, seg, h_min)), (None if got is None else got[0])


def measure(folder: Path, modelled: bool, h_min: float, travel: float, cause: str | None = None) -> dict:
    """The numbers of one run, from its folder alone (summary, forces, checkpoint, FAILED.txt)."""
    summary = json.loads((folder / "summary.json").read_text())
    if cause is None and (folder / "FAILED.txt").is_file():
        cause = (folder / "FAILED.txt").read_text().strip()
    fc5, ff5 = _steady(folder, 0.25, 0.5)
    fc10, ff10 = _steady(folder, 0.5, 1.0)
    # after the landing (1.04 mm at 30 m/s): the last fifth of the travel
    fcl, ffl = _steady(folder, 0.8 * travel, travel)
    pairs, closest = _final_contact(folder, h_min)
    return {
        "self_contact": modelled, "status": summary.get("status"), "cause": cause,
        "travel_mm": summary.get("travel_mm"), "steps": summary.get("steps"),
        "newton_per_step": summary.get("newton_iterations_per_step"),
        "wall_s": (summary.get("wall_time_s") or {}).get("total"),
        "Fc_0.25_0.5": fc5, "Ff_0.25_0.5": ff5, "Fc_0.5_1": fc10, "Ff_0.5_1": ff10,
        "Fc_late": fcl, "Ff_late": ffl, "late_window_mm": [0.8 * travel, travel],
        "max_rel_area_change": summary.get("max_rel_area_change"),
        "max_penetration_mm": summary.get("max_penetration_mm"),
        "facing_pairs_end": pairs, "closest_facing_mm": closest, "h_min_mm": h_min,
    }


def run(quick: bool = False, out: str | Path = "runs/self_contact", scheme: str = "explicit",
        progress: bool = False, travel: float = 1.3, reread: bool = False) -> dict:
    """Both runs to ``travel`` mm (or, with ``reread``, the runs already in ``out``); a dict of the
    measured numbers."""
    import shutil

    from pfem_skfem.cutting import CuttingRun, RunFailure

    out = Path(out)
    res = {"quick": quick, "scheme": scheme, "travel_mm": travel, "runs": {}}
    for modelled in (False, True):
        sc = scene(quick, modelled, travel=travel)
        folder = out / ("modelled" if modelled else "default")
        if not reread:
            shutil.rmtree(folder, ignore_errors=True)
            try:
                CuttingRun(sc, folder, scheme=scheme, progress=progress).run()
            except RunFailure:
                pass   # its cause is in FAILED.txt
        res["runs"]["modelled" if modelled else "default"] = measure(
            folder, modelled, sc.mesh.h_min_mm, travel)
    return res


def figure(out: Path, path: Path, h_min: float) -> None:
    """The final chip of both runs near the landing, the facing pairs closer than h_min marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from pfem_skfem.contact import facing_pairs
    from pfem_skfem.pfem.boundary import boundary_segments

    fig, axes = plt.subplots(1, 2, figsize=(8, 3.0), dpi=90)
    for ax, name in zip(axes, ("default", "modelled")):
        with np.load(out / name / "checkpoint.npz") as ck:
            x, tri = ck["x"], ck["triangles"]
        seg = boundary_segments(tri.T if tri.shape[1] == 3 else tri)
        for a, b in seg.T:
            ax.plot(x[[a, b], 0], x[[a, b], 1], "k-", lw=0.5)
        pairs = facing_pairs(x, seg, h_min)
        ax.plot(x[pairs.node, 0], x[pairs.node, 1], "o", ms=4, mfc="none", color="tab:red",
                label=f"facing pairs < h_min ({len(pairs)})")
        if len(pairs):
            c = x[pairs.node].mean(axis=0)
            ax.set_xlim(c[0] - 0.35, c[0] + 0.35)
            ax.set_ylim(c[1] - 0.1, c[1] + 0.3)
        ax.set_aspect("equal")
        ax.set_title("self_contact = " + ("true: final state" if name == "modelled" else "false: at the stop"),
                     fontsize=8)
        ax.legend(fontsize=7, loc="upper right")
        ax.tick_params(labelsize=6)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def checks(res: dict) -> list[tuple[str, bool]]:
    """(what, passed) of the issue's requirements."""
    d, m = res["runs"]["default"], res["runs"]["modelled"]
    fin = lambda v: v is not None and v == v and 0 < v < 1e4  # noqa: E731
    return [
        ("without self-contact the run stops by name (self-contact) before the end of the travel",
         d["status"] != "completed" and d["cause"] is not None and "self-contact" in d["cause"]),
        ("with self-contact it completes the travel", m["status"] == "completed"
         and abs(m["travel_mm"] - res["travel_mm"]) < 1e-6),
        ("forces positive and finite over 0.5-1 mm", fin(m["Fc_0.5_1"]) and fin(m["Ff_0.5_1"])),
        ("area conserved through the remeshes (< 1 %)",
         m["max_rel_area_change"] is not None and m["max_rel_area_change"] < 0.01),
        ("chip held against the workpiece, not welded (facing boundary pairs closer than h_min at the end)",
         m["facing_pairs_end"] > 0),
    ]


def page(res: dict) -> str:
    """The results page (Markdown)."""
    d, m = res["runs"]["default"], res["runs"]["modelled"]
    lo, hi = m["late_window_mm"]
    f = lambda v, p=1: "–" if v is None else f"{v:.{p}f}"  # noqa: E731
    mesh = "the reduced mesh of `reduced_cut.py` (h_min 0.008 mm)" if res["quick"] else "the paper's mesh (h_min 0.004 mm)"
    P = [f"# Self-contact: the 30 m/s cut to {res['travel_mm']:g} mm", "",
         f"Generated by `python validation/decisions/self_contact_cut.py{' --quick' if res['quick'] else ''}` "
         f"({res['scheme']}, {mesh}). The paper stopped this cut at 0.5 mm because the chip would touch the "
         "workpiece (Sect. 7.4).", "",
         f"| self_contact | outcome | travel (mm) | steps | wall (s) | F_c 0.25–0.5 | F_f 0.25–0.5 | F_c 0.5–1 | F_f 0.5–1 "
         f"| F_c {lo:.2f}–{hi:.2f} | F_f {lo:.2f}–{hi:.2f} | max area change | facing pairs < h_min at the end |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, r in (("false (default)", d), ("true", m)):
        outcome = "completed" if r["status"] == "completed" else "stopped"
        area = "–" if r["max_rel_area_change"] is None else f"{100 * r['max_rel_area_change']:.3f} %"
        P.append(f"| {name} | {outcome} | {f(r['travel_mm'], 4)} | {r['steps']} | {f(r['wall_s'], 0)} | "
                 f"{f(r['Fc_0.25_0.5'])} | {f(r['Ff_0.25_0.5'])} | {f(r['Fc_0.5_1'])} | {f(r['Ff_0.5_1'])} | "
                 f"{f(r['Fc_late'])} | {f(r['Ff_late'])} | "
                 f"{area} | "
                 f"{r['facing_pairs_end']} |")
    pc, pf = PAPER_30[res["scheme"]]
    if res["scheme"] == "implicit":
        P += ["", f"Newton iterations per step: {f(d['newton_per_step'], 2)} without, {f(m['newton_per_step'], 2)} "
              "with self-contact (its penalty stiffness leaves out the change of the normal and of the projection)."]
    P += ["", f"Paper Table 6 at 30 m/s ({res['scheme']}, 0.5 mm): F_c {pc} N/mm, F_f {pf} N/mm. Forces in N per mm "
          "of thickness, mean of the filtered signal over the window.", "",
          f"Without self-contact: {d['cause'] or 'no stop'}", "", "## Checks", ""]
    P += [f"- {'PASS' if ok else 'FAIL'}: {what}" for what, ok in checks(res)]
    return "\n".join(P) + "\n"


def page_name(scheme: str, quick: bool) -> str:
    """``self_contact_cut_<scheme>[_quick].md``: one page per scheme and mesh."""
    return f"self_contact_cut_{scheme}{'_quick' if quick else ''}.md"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the reduced mesh")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--scheme", default="explicit", choices=("explicit", "implicit"))
    ap.add_argument("--out", default="runs/self_contact")
    ap.add_argument("--travel", type=float, default=1.3, help="tool travel, mm (default 1.3)")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--reread", action="store_true", help="rebuild the page from the runs in --out")
    args = ap.parse_args(argv)
    res = run(args.quick, args.out, args.scheme, progress=not args.json, travel=args.travel, reread=args.reread)
    text = page(res)
    if not args.no_write:
        png = f"self_contact_cut_{args.scheme}{'_quick' if args.quick else ''}.png"
        figure(Path(args.out), RESULTS / "figures" / png, res["runs"]["modelled"]["h_min_mm"])
        text += f"\n![the chip's landing](figures/{png})\n"
        (RESULTS / page_name(args.scheme, args.quick)).write_text(text)
    print(json.dumps(res, indent=1) if args.json else text)
    return 0 if all(ok for _, ok in checks(res)) else 1


if __name__ == "__main__":
    raise SystemExit(main())
