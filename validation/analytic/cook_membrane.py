r"""Cook's membrane: volumetric locking of P1 triangles and its cure by P1/P1-PPP.

A tapered panel with corners (0, 0), (48, 44), (48, 60), (0, 44) is clamped on its left edge and
loaded on its right edge by a uniformly distributed vertical shear of unit total force (traction
1/16 per unit length). Linear plane strain, λ = 7500, G = 0.375 (ν ≈ 0.49998, nearly
incompressible), κ = λ + 2G/3. Quantity of interest: the vertical displacement of the middle of the
right edge, (48, 52); reference 16.4326 (converged nearly-incompressible solution).

* ``irreducible``: ``K u = f`` with ``c = λ 1⊗1 + 2G I_sym`` (P1 displacement only): locks.
* ``mixed``: P1 displacement / P1 pressure with the Polynomial Pressure Projection (Eqs. 36–40
  linearized at J = 1, F = I, σ = 0 so no geometric term):

  .. math::
     \begin{bmatrix} K_{dev} & K_{up} \\ K_{pu} & -(M_p + M_{stab}) \end{bmatrix}
     \begin{bmatrix} u \\ p \end{bmatrix} = \begin{bmatrix} f \\ 0 \end{bmatrix},

  ``K_dev`` with the plane-strain deviatoric moduli ``2G (I_sym − ⅓ 1⊗1)`` (3D deviator),
  ``K_pu = K_upᵀ`` at J = 1, ``M_p = ∫ NᵀN/κ``, ``M_stab = (α/G) ∫ (NᵀN − ÑᵀÑ)``, α = 1.
* ``nodal_pressure``: the averaged nodal pressure (``pfem_skfem.fem.nodal_pressure``): the same
  system with ``M_p`` lumped (row sums) and no ``M_stab``; the pressure is then a nodal average
  that the explicit scheme computes without a solve.

Every operator is a form of :mod:`pfem_skfem.fem.forms`. Usage::

    python validation/analytic/cook_membrane.py                       # table, both formulations
    python validation/analytic/cook_membrane.py --n 32 --formulation mixed --json
    python validation/analytic/cook_membrane.py --plot cook.png --csv cook.csv
    python validation/analytic/cook_membrane.py --quick               # n = 4 … 32 only
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import spsolve
from skfem import FacetBasis, LinearForm, MeshTri, asm

from pfem_skfem.fem import forms

LAMBDA, SHEAR = 7500.0, 0.375
KAPPA = LAMBDA + 2.0 * SHEAR / 3.0
REFERENCE = 16.4326
TIP = (48.0, 52.0)
FORMULATIONS = ("irreducible", "mixed", "nodal_pressure")


def cook_mesh(n: int) -> MeshTri:
    """Structured n×n quadrilaterals of the bilinear map of the unit square, each split into two
    counter-clockwise triangles along the (i, j)–(i+1, j+1) diagonal. ``n`` even puts a node at
    (48, 52)."""
    if n < 2 or n % 2:
        raise ValueError(f"n must be an even integer >= 2, got {n}")
    xi, eta = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1), indexing="ij")
    x = 48.0 * xi
    y = 44.0 * xi + eta * (44.0 + 16.0 * xi - 44.0 * xi)
    p = np.array([x.ravel(), y.ravel()])
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    b, c, d = a + (n + 1), a + (n + 1) + 1, a + 1
    t = np.hstack([np.array([a, b, c]), np.array([a, c, d])])
    return MeshTri(p, t, sort_t=False)


def voigt_moduli(formulation: str, nelem: int) -> np.ndarray:
    """(nelem, 3, 3) plane-strain moduli on [ε_xx, ε_yy, 2ε_xy]: full isotropic (irreducible)
    or deviatoric 2G(I_sym − ⅓ 1⊗1) (mixed)."""
    G = SHEAR
    if formulation == "irreducible":
        c = np.array([[LAMBDA + 2 * G, LAMBDA, 0], [LAMBDA, LAMBDA + 2 * G, 0], [0, 0, G]])
    else:
        c = np.array([[4 * G / 3, -2 * G / 3, 0], [-2 * G / 3, 4 * G / 3, 0], [0, 0, G]])
    return np.broadcast_to(c, (nelem, 3, 3))


@LinearForm
def _shear_load(v, w):
    return v[1] / 16.0  # unit total force over the 16 mm right edge


def solve(n: int, formulation: str = "mixed"):
    """Solve Cook's membrane on the n×n mesh.

    Returns
    -------
    mesh, u, p
        Mesh, nodal displacements (nnodes, 2) [mm] and nodal pressures (nnodes,) [MPa]
        (``None`` for the irreducible formulation).
    """
    if formulation not in FORMULATIONS:
        raise ValueError(f"formulation must be one of {FORMULATIONS}, got {formulation!r}")
    mesh = cook_mesh(n)
    bases = forms.build_bases(mesh)
    ne, nn = mesh.t.shape[1], mesh.p.shape[1]
    K = forms.material_stiffness(bases, voigt_moduli(formulation, ne))
    right = mesh.facets_satisfying(lambda x: np.isclose(x[0], 48.0))
    f = asm(_shear_load, FacetBasis(mesh, bases.u1.elem, facets=right))
    clamped = bases.u.nodal_dofs[:, np.isclose(mesh.p[0], 0.0)].ravel()
    nu = K.shape[0]
    if formulation in ("mixed", "nodal_pressure"):
        Kup = forms.up_coupling(bases)
        Kpu = forms.pu_coupling(bases, J=1.0)
        Mp = forms.pressure_mass(bases, KAPPA, J=1.0)
        if formulation == "mixed":
            Mpp = Mp + forms.stabilization_matrix(bases, SHEAR, J=1.0, alpha=1.0)
        else:
            Mpp = sparse.diags(np.asarray(Mp.sum(axis=1)).ravel())
        A = sparse.bmat([[K, Kup], [Kpu, -Mpp]], format="csr")
        rhs = np.concatenate([f, np.zeros(nn)])
    else:
        A, rhs = K, f
    free = np.setdiff1d(np.arange(A.shape[0]), clamped)
    x = np.zeros(A.shape[0])
    x[free] = spsolve(A[free][:, free].tocsc(), rhs[free])
    u = x[bases.u.nodal_dofs].T
    return mesh, u, (x[nu:] if formulation != "irreducible" else None)


def tip_displacement(n: int, formulation: str = "mixed") -> float:
    """Vertical displacement [mm] of (48, 52), the middle of the loaded edge."""
    mesh, u, _ = solve(n, formulation)
    node = np.flatnonzero(np.isclose(mesh.p[0], TIP[0]) & np.isclose(mesh.p[1], TIP[1]))
    assert node.size == 1
    return float(u[node[0], 1])


def _record(n, formulation):
    v = tip_displacement(n, formulation)
    return {"n": n, "formulation": formulation, "tip_displacement": v,
            "reference": REFERENCE, "relative_error": (v - REFERENCE) / REFERENCE}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, help="one mesh (even); default: a table over several n")
    ap.add_argument("--formulation", choices=FORMULATIONS, help="default: both")
    ap.add_argument("--json", action="store_true", help="print one JSON object (needs --n and "
                    "--formulation) or a JSON list")
    ap.add_argument("--quick", action="store_true", help="table over n = 4 … 32 only")
    ap.add_argument("--plot", metavar="FILE", help="write a convergence PNG")
    ap.add_argument("--csv", metavar="FILE", help="write the table as CSV")
    args = ap.parse_args(argv)
    ns = [args.n] if args.n else ([4, 8, 16, 32] if args.quick else [4, 8, 16, 32, 64, 128])
    fs = [args.formulation] if args.formulation else list(FORMULATIONS)
    rows = [_record(n, f) for f in fs for n in ns]
    if args.json:
        print(json.dumps(rows[0] if len(rows) == 1 else rows))
    else:
        print(f"Cook's membrane, v(48, 52); reference {REFERENCE}")
        print(f"{'formulation':>15} {'n':>5} {'v_tip':>10} {'rel. error':>11}")
        for r in rows:
            print(f"{r['formulation']:>15} {r['n']:>5} {r['tip_displacement']:>10.4f} "
                  f"{100 * r['relative_error']:>10.2f}%")
    if args.csv:
        with open(args.csv, "w") as fh:
            fh.write("formulation,n,tip_displacement,reference,relative_error\n")
            for r in rows:
                fh.write(f"{r['formulation']},{r['n']},{r['tip_displacement']:.8g},"
                         f"{REFERENCE},{r['relative_error']:.6g}\n")
    if args.plot:
        plot_convergence(rows, args.plot)
    return 0


def plot_convergence(rows, filename):
    """Tip displacement versus elements per side, both formulations, reference line."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for f, marker in zip(FORMULATIONS, "os^"):
        rs = [r for r in rows if r["formulation"] == f]
        if rs:
            ax.semilogx([r["n"] for r in rs], [r["tip_displacement"] for r in rs],
                        marker=marker, label=f)
    ax.axhline(REFERENCE, color="k", ls="--", lw=0.8, label=f"reference {REFERENCE}")
    ax.set_xscale("log", base=2)
    ax.set_xlabel("elements per side n")
    ax.set_ylabel("v(48, 52) [mm]")
    ax.set_title("Cook's membrane, ν ≈ 0.49998")
    ax.legend()
    fig.tight_layout()
    fig.savefig(filename, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
