"""Write the numbers of the README's status section from the results tables of validation/results/.

Every number the README quotes about our results comes from a CSV that a validation script wrote
from the current code; this script turns them into the block between the markers
``<!-- status:begin -->`` and ``<!-- status:end -->`` of README.md, and
``tests/test_readme_numbers.py`` checks that the README holds exactly that block. After
regenerating a results table, run::

    python validation/readme_status.py            # rewrite the block in README.md
    python validation/readme_status.py --check    # exit 1 if README.md is out of date

Sources: ``paper_comparison.csv`` (``validation/paper/paper_comparison.py`` over the full 10 m/s runs),
``reduced_cut.csv`` (``validation/paper/reduced_cut.py --quick``), ``scheme_agreement.csv``
(``validation/decisions/scheme_agreement.py --quick``), ``locking.csv`` (``validation/decisions/locking.py``),
``nodal_pressure_cut.csv`` (``validation/decisions/nodal_pressure_cut.py --quick``),
``contact_convergence_steps.csv`` / ``_kappa.csv`` (``validation/decisions/contact_convergence.py --only steps``
/ ``--only kappa``), ``converged_reference.csv`` (``validation/verification/converged_reference.py`` over the
mesh studies).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
README = HERE.parent / "README.md"
sys.path.insert(0, str(HERE))
from common import mesh_error_bars  # noqa: E402

BEGIN = "<!-- status:begin: written by `python validation/readme_status.py` from validation/results/ -->"
END = "<!-- status:end -->"


def _rows(name: str) -> list[dict]:
    with open(RESULTS / name, newline="") as fh:
        return list(csv.DictReader(fh))


def _f(row: dict, key: str) -> float:
    return float(row[key])


def status_block() -> str:
    """The README lines of the status block (markers included)."""
    full = {(r["scheme"], r["formulation"]): r for r in _rows("paper_comparison.csv")
            if r["speed_m_s"] == "10" and r["status"] == "completed"}
    e, i = full[("explicit", "mixed")], full[("implicit", "mixed")]
    lines = [BEGIN,
             f"- The paper's 10 m/s cut on its mesh, 1 mm of travel (`validation/results/paper_comparison.md`): "
             f"F_c = {_f(e, 'Fc_N_per_mm'):.1f} / {_f(i, 'Fc_N_per_mm'):.1f} N/mm and F_f = "
             f"{_f(e, 'Ff_N_per_mm'):.1f} / {_f(i, 'Ff_N_per_mm'):.1f} N/mm (explicit / implicit), against "
             f"Table 6's {e['paper_Fc_N_per_mm']} / {i['paper_Fc_N_per_mm']} and {e['paper_Ff_N_per_mm']} / "
             f"{i['paper_Ff_N_per_mm']} N/mm; max temperature "
             f"{_f(e, 'max_temperature_K'):.0f} / {_f(i, 'max_temperature_K'):.0f} K (paper ≈920 K). "
             f"{e['steps']} / {i['steps']} steps in {_f(e, 'wall_h'):.2f} / {_f(i, 'wall_h'):.2f} h on this "
             f"machine, {_f(e, 'ms_per_step'):.2f} / {_f(i, 'ms_per_step'):.0f} ms per step (paper: "
             f"{e['paper_wall_h']} / {i['paper_wall_h']} h); {_f(i, 'newton_per_step'):.1f} Newton "
             f"iterations per implicit step."]
    bars = mesh_error_bars(RESULTS / "converged_reference.csv")
    keys = [(10.0, s, o) for o in ("Fc_N_per_mm", "Ff_N_per_mm") for s in ("explicit", "implicit")]
    if all(k in bars for k in keys):
        b = [100 * bars[k]["rel"] for k in keys]
        lines[-1] += (f" The mesh error bar of these numbers on the paper's mesh (mesh-convergence study of the "
                      f"same cut, `validation/results/converged_reference.md`): F_c ±{b[0]:.1f} / ±{b[1]:.1f} %, "
                      f"F_f ±{b[2]:.1f} / ±{b[3]:.1f} %.")
    npe = full.get(("explicit", "nodal_pressure"))
    if npe:
        lines.append(f"- The averaged nodal pressure element (`formulation = \"nodal_pressure\"`, explicit, no "
                     f"pressure solve) on the same cut: F_c = {_f(npe, 'Fc_N_per_mm'):.1f} N/mm, F_f = "
                     f"{_f(npe, 'Ff_N_per_mm'):.1f} N/mm in {_f(npe, 'wall_h'):.2f} h ({_f(npe, 'ms_per_step'):.2f} ms "
                     f"per step).")
    red = {r["scheme"]: r for r in _rows("reduced_cut.csv")}
    lines.append(f"- The reduced cut of the test suite (0.2 mm, initial spacing 0.025 mm, h_min 0.008 mm; "
                 f"`validation/results/reduced_cut.md`): F_c = {_f(red['explicit'], 'Fc_N_per_mm'):.1f} / "
                 f"{_f(red['implicit'], 'Fc_N_per_mm'):.1f} N/mm, F_f = {_f(red['explicit'], 'Ff_N_per_mm'):.1f} / "
                 f"{_f(red['implicit'], 'Ff_N_per_mm'):.1f} N/mm (explicit / implicit).")
    agree = _rows("scheme_agreement.csv")
    speeds = ", ".join(r["speed_m_s"] for r in agree)
    lines.append(f"- Explicit and implicit on the reduced cut at {speeds} m/s agree within "
                 f"{100 * max(abs(_f(r, 'dFc_rel')) for r in agree):.1f} % in F_c and "
                 f"{100 * max(abs(_f(r, 'dFf_rel')) for r in agree):.1f} % in F_f "
                 f"(`validation/results/scheme_agreement.md`; the implicit contact is an augmented "
                 f"Lagrangian, `validation/results/contact_convergence.md`).")
    steps, kappa = _rows("contact_convergence_steps.csv"), _rows("contact_convergence_kappa.csv")

    def spread(rows, key):
        v = [_f(r, key) for r in rows]
        return 100 * (max(v) - min(v)) / (sum(v) / len(v))

    ns = sorted(int(float(r["steps_per_mm"])) for r in steps)
    ks = sorted(float(r["penalty_E_hmin"]) for r in kappa)
    lines.append(f"- The implicit contact force does not depend on the numerical knobs (reduced cut, 0.4 mm; "
                 f"`validation/results/contact_convergence_steps.md`, `_kappa.md`): over {ns[0]}–{ns[-1]} "
                 f"steps/mm F_c spreads {spread(steps, 'Fc_N_per_mm'):.2f} % and F_f "
                 f"{spread(steps, 'Ff_N_per_mm'):.2f} %; "
                 f"over κ = {ks[0]:g}–{ks[-1]:g} E·h_min, {spread(kappa, 'Fc_N_per_mm'):.2f} % and "
                 f"{spread(kappa, 'Ff_N_per_mm'):.2f} %.")
    lock = _rows("locking.csv")
    excess = " / ".join(f"{100 * (_f(r, 'Fc_irreducible_N_per_mm') / _f(r, 'Fc_mixed_N_per_mm') - 1):+.1f} %"
                        for r in lock)
    hmins = " / ".join(f"{_f(r, 'h_min_mm'):.4g}" for r in lock)
    lines.append(f"- Locking: the irreducible element raises F_c by {excess} at h_min = {hmins} mm "
                 f"(`validation/results/locking.md`; the paper reports +6 % on its mesh).")
    nodal = {r["formulation"]: r for r in _rows("nodal_pressure_cut.csv")}
    if "nodal_pressure" in nodal:
        m, n_ = nodal["mixed"], nodal["nodal_pressure"]
        lines.append(f"- On the reduced cut the nodal pressure element gives F_c = {_f(n_, 'Fc_N_per_mm'):.1f} N/mm "
                     f"against the mixed element's {_f(m, 'Fc_N_per_mm'):.1f} at {_f(n_, 'ms_per_step'):.3f} against "
                     f"{_f(m, 'ms_per_step'):.3f} ms per step (`validation/results/nodal_pressure_cut.md`).")
    lines.append(END)
    return "\n".join(lines)


def _replace(text: str, block: str) -> str:
    a = text.index(BEGIN.split(":")[0])
    b = text.index(END) + len(END)
    return text[:a] + block + text[b:]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if README.md is out of date")
    args = ap.parse_args(argv)
    text = README.read_text()
    new = _replace(text, status_block())
    if args.check:
        if new != text:
            print("README.md's status block is out of date: run python validation/readme_status.py")
            return 1
        return 0
    README.write_text(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
