"""What the ``[fast]`` extra (Intel MKL PARDISO) buys the implicit step and what it weighs (issue 27 item 3).

The README's install solves the implicit scheme's u–p Newton systems with SuperLU (scipy); the
``[fast]`` extra adds ``pypardiso`` and, through it, Intel MKL, and ``solver = "auto"`` then takes
PARDISO (``pfem_skfem/fem/direct_solver.py``; SuperLU stays the fallback of a failed import or a
failed factorization, tests/test_assembly.py). Since the Newton systems are solved by GMRES on kept
factors (``NewtonOptions.krylov``), a factorization is rare and the step's cost is mostly solves
with the factors, which the two libraries do at about the same speed. This script measures both
sides of the decision in the environment it runs in (which must have the extra):

* **the implicit step**, with each solver, on the cached checkpoint of ``benchmarks/bench_cut.py``
  (the paper's 10 m/s cut at 1 mm, 5.3k particles; ``python benchmarks/cut_checkpoint.py --scheme
  implicit`` makes it), ``--steps`` steps from the same state, in the order SuperLU, PARDISO,
  PARDISO, SuperLU in one process (one thread): the median CPU and wall ms per step of each, the
  ratio, and Newton iterations, factorizations and GMRES iterations per step;
* **the install**: the bytes on disk of the distributions the extra adds (``pypardiso`` and its
  requirements not already required by ``pfem_skfem``), against those of the README's install
  (``pfem_skfem``'s requirements, recursively), read from the installed distributions' file
  records (``importlib.metadata``).

    python validation/decisions/fast_solver.py [--steps 20]

Writes ``validation/results/fast_solver.md`` and ``.csv`` (unless ``--no-write``).
"""

from __future__ import annotations

import argparse
import csv
import importlib.metadata as md
import os
import re
import statistics
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RESULTS = HERE.parent / "results"
sys.path.insert(0, str(ROOT / "benchmarks"))


def _name(requirement: str) -> str | None:
    """The distribution name of a requirement string, None for one behind an extra."""
    if "extra ==" in requirement.replace('"', "").replace("'", ""):
        return None
    m = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", requirement)
    return m.group(1) if m else None


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def closure(root: str) -> set[str]:
    """The installed distributions ``root`` requires, recursively (itself included), canonical names."""
    seen: set[str] = set()
    todo = [root]
    while todo:
        name = _canonical(todo.pop())
        if name in seen:
            continue
        try:
            reqs = md.requires(name) or []
        except md.PackageNotFoundError:
            continue                      # a requirement of another platform, not installed
        seen.add(name)
        todo += [n for n in map(_name, reqs) if n]
    return seen


def size_mb(names: set[str]) -> float:
    """Bytes on disk of the files the distributions' records list, in MB (10⁶ bytes)."""
    total = 0
    for name in names:
        for f in md.distribution(name).files or []:
            p = Path(f.locate())
            if p.is_file():
                total += p.stat().st_size
    return total / 1e6


def measure_step(steps: int) -> dict[str, list[dict]]:
    """{solver: [two measurements]} of the implicit step, order SuperLU, PARDISO, PARDISO, SuperLU."""
    from bench_cut import CHECKPOINT_IMPLICIT, measure

    from pfem_skfem.fem import direct_solver

    if not CHECKPOINT_IMPLICIT.exists():
        raise SystemExit(f"fast_solver: no checkpoint at {CHECKPOINT_IMPLICIT}; make it with "
                         "python benchmarks/cut_checkpoint.py --scheme implicit")
    out: dict[str, list[dict]] = {"splu": [], "pardiso": []}
    for solver in ("splu", "pardiso", "pardiso", "splu"):
        # splu: pardiso_available() False, so "auto" resolves to SuperLU (as without the extra)
        direct_solver._PARDISO = False if solver == "splu" else None
        out[solver].append(measure(CHECKPOINT_IMPLICIT, "implicit", steps))
        print(f"  {solver:8s} {out[solver][-1]['cpu_ms_per_step']:7.1f} ms CPU per step", flush=True)
    direct_solver._PARDISO = None
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20, help="implicit steps per measurement")
    ap.add_argument("--no-write", action="store_true", help="print only")
    a = ap.parse_args(argv)
    for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ.setdefault(k, "1")
    from pfem_skfem.fem.direct_solver import pardiso_available
    if not pardiso_available():
        raise SystemExit("fast_solver: PARDISO is not installed here (pip install -e \".[fast]\"); "
                         "this script compares it with SuperLU")
    base = closure("pfem_skfem")
    extra = closure("pypardiso") - base
    base_mb, extra_mb = size_mb(base), size_mb(extra)
    m = measure_step(a.steps)
    rows = []
    for solver, runs in m.items():
        rows.append({
            "solver": solver,
            "cpu_ms_per_step": statistics.median(r["cpu_ms_per_step"] for r in runs),
            "wall_ms_per_step": statistics.median(r["wall_ms_per_step"] for r in runs),
            "cpu_ms_runs": " / ".join(f"{r['cpu_ms_per_step']:.1f}" for r in runs),
            "newton_iterations": runs[0]["newton_iterations"],
            "factorizations_per_step": runs[0]["factorizations_per_step"],
            "krylov_iterations_per_step": runs[0]["krylov_iterations_per_step"],
            "Fc": runs[0]["Fc_N_per_mm"], "Ff": runs[0]["Ff_N_per_mm"],
        })
    su, pa = rows
    ratio = su["cpu_ms_per_step"] / pa["cpu_ms_per_step"]
    lines = [
        "# The `[fast]` extra: what MKL PARDISO buys the implicit step and what it weighs",
        "",
        f"Written by `python validation/decisions/fast_solver.py --steps {a.steps}` (issue 27 item 3). "
        f"The implicit step of the paper's 10 m/s cut at 1 mm ({m['splu'][0]['particles']} particles, "
        f"{m['splu'][0]['triangles']} triangles; `benchmarks/bench_cut.py`'s checkpoint), {a.steps} "
        "steps from the same state per measurement, SuperLU, PARDISO, PARDISO, SuperLU in one process, "
        "one thread; Newton systems by GMRES on kept factors (the cutting scene's default).",
        "",
        "| solver | CPU ms per step (median; runs) | wall ms per step | Newton it./step | factorizations/step | GMRES it./step | F_c (N/mm) | F_f (N/mm) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {'SuperLU (README install)' if r['solver'] == 'splu' else 'PARDISO ([fast])'} | "
                     f"{r['cpu_ms_per_step']:.1f} ({r['cpu_ms_runs']}) | {r['wall_ms_per_step']:.1f} | "
                     f"{r['newton_iterations']:.2f} | {r['factorizations_per_step']:.2f} | "
                     f"{r['krylov_iterations_per_step']:.2f} | {r['Fc']:.4f} | {r['Ff']:.4f} |")
    lines += [
        "",
        f"PARDISO makes the implicit step {ratio:.2f}× faster (CPU, medians). The README's install "
        f"(`pfem_skfem` and what it requires: {len(base)} distributions) takes {base_mb:.0f} MB on "
        f"disk here; the extra adds {len(extra)} distributions ({', '.join(sorted(extra))}) and "
        f"{extra_mb:.0f} MB, {100 * extra_mb / base_mb:.0f} % more.",
        "",
        "The decision: the README's install stays SuperLU, and the README names the extra with this "
        "page. A factor of this size on the implicit step alone does not pay for a download of that "
        "size for every user (the explicit scheme does not use it); a user who runs long implicit "
        "studies installs it, and `solver = \"auto\"` takes it with no other change.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if not a.no_write:
        RESULTS.mkdir(exist_ok=True)
        (RESULTS / "fast_solver.md").write_text(text)
        with open(RESULTS / "fast_solver.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]) + ["install_mb"])
            w.writeheader()
            for r in rows:
                w.writerow({**r, "install_mb": round(base_mb if r["solver"] == "splu" else base_mb + extra_mb, 1)})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
