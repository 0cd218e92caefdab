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

#: name -> NewtonOptions edits
VARIANTS = {
    "modified Newton": {"reuse_factorization": True, "krylov": False},
    "full Newton": {"reuse_factorization": False, "krylov": False},
    "GMRES on the last factorization": {"krylov": True},
    "GMRES, refactorized after > 5": {"krylov": True, "krylov_refresh": 5},
    "GMRES, refactorized after > 7": {"krylov": True, "krylov_refresh": 7},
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
    print(f"{'variant':34s} {'CPU ms':>8s} {'wall ms':>8s} {'ratio':>6s} {'Newton':>6s} {'factor.':>7s} "
          f"{'GMRES':>6s} {'F_c':>9s} {'F_f':>9s}", file=sys.stderr if a.json else sys.stdout)
    for name, m in out.items():
        print(f"{name:34s} {m['cpu_ms_per_step']:8.1f} {m['wall_ms_per_step']:8.1f} "
              f"{ref['cpu_ms_per_step'] / m['cpu_ms_per_step']:6.2f} {m['newton_iterations']:6.2f} "
              f"{m['factorizations_per_step']:7.2f} {m['krylov_iterations_per_step']:6.2f} "
              f"{m['Fc_N_per_mm']:9.4f} {m['Ff_N_per_mm']:9.4f}", file=sys.stderr if a.json else sys.stdout)
    if a.json:
        print(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
