"""Full Newton, modified Newton and GMRES on the last factorization, side by side (issue 27 item 2).

The implicit scheme from the cached checkpoint of ``bench_cut.py`` (5.3k particles, the paper's
mesh, ``cut_checkpoint.py --scheme implicit``), ``--steps`` steps per variant, each from the same
state, one after the other in one process (single thread): CPU and wall ms per step, Newton
iterations, factorizations and GMRES iterations per step, the phases of ``bench_cut.PHASES``, the
tool forces after the last step, and each variant's CPU time as a ratio to the first's.

    python benchmarks/bench_newton_linear.py --steps 20                 # PARDISO where installed
    python benchmarks/bench_newton_linear.py --steps 20 --solver splu   # SuperLU, the README install
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

#: name -> NewtonOptions edits (η: krylov_rtol, the GMRES forcing term; refresh: krylov_refresh)
VARIANTS = {
    "modified Newton": {"reuse_factorization": True, "krylov": False},
    "full Newton": {"reuse_factorization": False, "krylov": False},
    "GMRES, eta 1e-4, refresh none": {"krylov": True, "krylov_rtol": None, "krylov_refresh": None},
    "GMRES, eta 1e-2, refresh none": {"krylov": True, "krylov_rtol": 1e-2, "krylov_refresh": None},
    "GMRES, eta 1e-1, refresh none": {"krylov": True, "krylov_rtol": 1e-1, "krylov_refresh": None},
    "GMRES, eta 0.3, refresh none": {"krylov": True, "krylov_rtol": 0.3, "krylov_refresh": None},
    "GMRES, eta 1e-2, refresh 3": {"krylov": True, "krylov_rtol": 1e-2, "krylov_refresh": 3},
    "GMRES, eta 1e-2, refresh 4": {"krylov": True, "krylov_rtol": 1e-2, "krylov_refresh": 4},
    "GMRES, eta 1e-2, refresh 5 (default)": {"krylov": True, "krylov_rtol": 1e-2, "krylov_refresh": 5},
    "GMRES, eta 1e-2, refresh 6": {"krylov": True, "krylov_rtol": 1e-2, "krylov_refresh": 6},
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--json", action="store_true", help="print the JSON of every variant")
    ap.add_argument("--solver", choices=("auto", "splu"), default="auto",
                    help="splu: SuperLU even where PARDISO is installed (as without the [fast] extra)")
    a = ap.parse_args(argv)
    if a.solver == "splu":
        from pfem_skfem.fem import direct_solver
        direct_solver._PARDISO = False      # pardiso_available() is then False: "auto" is SuperLU
    for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ.setdefault(k, "1")
    from bench_cut import CHECKPOINT_IMPLICIT, measure

    out = {name: measure(CHECKPOINT_IMPLICIT, "implicit", a.steps, newton=edits) for name, edits in VARIANTS.items()}
    ref = next(iter(out.values()))
    print(f"{'variant':38s} {'CPU ms':>8s} {'wall ms':>8s} {'ratio':>6s} {'Newton':>6s} {'factor.':>7s} "
          f"{'GMRES':>6s} {'F_c':>9s} {'F_f':>9s}", file=sys.stderr if a.json else sys.stdout)
    for name, m in out.items():
        print(f"{name:38s} {m['cpu_ms_per_step']:8.1f} {m['wall_ms_per_step']:8.1f} "
              f"{ref['cpu_ms_per_step'] / m['cpu_ms_per_step']:6.2f} {m['newton_iterations']:6.2f} "
              f"{m['factorizations_per_step']:7.2f} {m['krylov_iterations_per_step']:6.2f} "
              f"{m['Fc_N_per_mm']:9.4f} {m['Ff_N_per_mm']:9.4f}", file=sys.stderr if a.json else sys.stdout)
    if a.json:
        print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
