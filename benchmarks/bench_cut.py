"""Cost of one step of each scheme in the full-scale 10 m/s cut, by phase (issue 11).

Starts from a checkpoint of ``validation/scenes/aisi4340_10.toml`` (the paper's mesh) at ≈5.4k
particles made by the scheme being timed (``cut10_checkpoint`` explicit, ``cut10_checkpoint_implicit``
implicit: why, see :mod:`cut_checkpoint`), generated once and cached in ``benchmarks/results/``
(gitignored). Each scheme is built on its state exactly as the run builds it
(:class:`pfem_skfem.cutting.CuttingRun` resumed from the checkpoint, the scheme overridden), one
warm-up step is taken (numba compilation, first factorizations), then ``--steps`` steps of the
run's own ``_advance`` (no remeshing, no output) are timed, CPU (``process_time``) and wall
(``perf_counter``) ms per step. Phases are the exclusive time of the project's functions listed in
``PHASES`` (each wrapped by a timer; a name the code under test does not have is skipped, so the
same script measures older revisions); ``other`` is the rest of the step.

    python benchmarks/bench_cut.py --json                       # this checkout
    python benchmarks/bench_cut.py --json --baseline d91130f    # and REV, side by side, with ratios

``--baseline REV`` checks REV out into a git worktree (``benchmarks/results/baseline-REV``, kept so
that its numba cache is compiled only once) and runs the same measurement (this script,
``PYTHONPATH`` = that worktree) in a subprocess, one after the other on the same checkpoint; both
measurements run single-thread (BLAS, MKL, OpenMP, numba). The checkpoint is read with the
revision's own reader (``pfem_skfem.cutting.run.checkpoint``), which is the same format back to d91130f.

The checkpoint's ``scene.toml`` is written by today's schema; a revision refuses keys it does not
know. Each revision gets the scene translated to its schema (read from ``git show REV:<schema
file>``, :func:`revision_schema`; :func:`scene_for_revision`): a key the revision lacks is dropped
if the scene's value is what that revision does without it (``SCENE_KEYS_ADDED``: the built-in
behaviour of the revisions before the key), if it is a numerical control (a tolerance, the
predictor, modified Newton: the revision then runs its own solver, whose cost is what the
comparison measures) or if it does not act in the scene (a key of the other scheme, of a contact
law not chosen); a model key whose value differs from the revision's built-in behaviour is refused
by name (the revision cannot compute the same model), as is a key with no record here.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from collections import defaultdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CHECKPOINT = HERE / "results" / "cut10_checkpoint" / "checkpoint.npz"
CHECKPOINT_IMPLICIT = HERE / "results" / "cut10_checkpoint_implicit" / "checkpoint.npz"

# phase -> callables "module:attr" or "module:Class.method" (exclusive times; missing ones skipped)
PHASES = {
    "explicit": {
        "contact": ["pfem_skfem.contact.tool_contact:ToolContact.correction"],
        "energy check": ["pfem_skfem.integrators.energy_balance:EnergyBalance.check",
                         "pfem_skfem.integrators.energy_balance:EnergyBalance.add_work",
                         "pfem_skfem.integrators.explicit_kernels:explicit_energy_pass"],
        "kinematics": ["pfem_skfem.integrators.explicit_kernels:explicit_kinematics_pass",
                       "pfem_skfem.integrators.explicit_kernels:explicit_predictor"],
        "return mapping": ["pfem_skfem.material.workspace:ReturnMappingWorkspace.run"],
        # the factorization's solve (a SuperLU object's method: timed through a proxy, _patch)
        "pressure solve": ["pfem_skfem.fem.pressure:PressureProjection.lu",
                           "pfem_skfem.integrators.explicit_kernels:scatter_thirds"],
        "node pass": ["pfem_skfem.integrators.explicit_kernels:explicit_node_pass"],
        "heat": ["pfem_skfem.integrators.explicit_kernels:explicit_heat_update",
                 "pfem_skfem.integrators.thermal:ExplicitHeat.step"],
        "fused passes": ["pfem_skfem.integrators.explicit_kernels:explicit_element_pass",
                         "pfem_skfem.integrators.explicit_kernels:explicit_nodes_pass"],
    },
    "implicit": {
        "return mapping": ["pfem_skfem.integrators.implicit:return_mapping"],
        "tangent moduli": ["pfem_skfem.integrators.implicit:spatial_tangent"],
        "assembly": ["pfem_skfem.fem.assembly:fill_mechanical",
                     "pfem_skfem.fem.assembly:FixedPattern.matrix",
                     "pfem_skfem.fem.assembly:FixedPattern.add_matrix"],
        "linear solve": ["pfem_skfem.fem.assembly:solve",
                         "pfem_skfem.integrators.implicit:ImplicitIntegrator._solve",
                         "pfem_skfem.fem.direct_solver:PatternSolver.solve_again"],
        "Krylov solve": ["pfem_skfem.fem.direct_solver:PatternSolver.krylov"],
        "contact": ["pfem_skfem.contact.tool_contact:ToolContact.penalty"],
        "heat": ["pfem_skfem.integrators.thermal:ImplicitHeat.solve"],
        "residual": ["pfem_skfem.integrators.implicit:ImplicitIntegrator._evaluate"],
    },
}


#: the revision's schema file, newest layout first (``git show REV:path``)
SCHEMA_FILES = ("pfem_skfem/cutting/scene/schema.py", "pfem_skfem/cutting/scene_schema.py",
                "pfem_skfem/cutting/scene.py")


def _always(scene: dict) -> bool:
    return True


def _augmented(scene: dict) -> bool:
    return scene.get("tool", {}).get("contact", "augmented") == "augmented"


#: keys added to the scene since d91130f (the oldest revision this script claims):
#: (section, key) -> (schemes it acts on, kind, built-in value, acts(scene dict) -> bool).
#: kind "model": revisions without the key behave as the built-in value (None: as no value of it);
#: "control": a numerical control or guard that does not define the model.
SCENE_KEYS_ADDED = {
    ("tool", "contact"): (("implicit",), "model", "penalty", _always),   # Eq. 86's penalty
    ("tool", "penalty_E_hmin"): (("implicit",), "model", None,
                                 lambda sc: _augmented(sc) or sc.get("physics", {}).get("self_contact", False)),
    ("tool", "penetration_tol_mm"): (("implicit",), "model", None, _augmented),
    ("tool", "max_augmentations"): (("implicit",), "control", None, _augmented),
    ("tool", "implicit_impact"): (("implicit",), "model", "elastic", _always),  # the trapezoidal reflection
    ("scheme", "fallback"): (("explicit", "implicit"), "model", "none", _always),
    ("physics", "conduction"): (("explicit", "implicit"), "model", True, _always),
    ("physics", "self_contact"): (("explicit", "implicit"), "model", False, _always),
    ("explicit", "mass_scaling"): (("explicit",), "model", 1.0, _always),
    ("explicit", "mass_scaling_kinetic_limit"): (
        ("explicit",), "control", None, lambda sc: sc.get("explicit", {}).get("mass_scaling", 1.0) != 1.0),
    ("implicit", "correction_tolerance"): (("implicit",), "control", None, _always),
    ("implicit", "reuse_factorization"): (("implicit",), "control", None, _always),
    ("implicit", "predictor"): (("implicit",), "control", None, _always),
    ("implicit", "krylov"): (("implicit",), "control", None, _always),
    # single-step central differences are what every revision before the key does
    ("explicit", "subcycling"): (("explicit",), "model", False, _always),
    ("explicit", "mass_scaling_target_step"): (("explicit",), "model", 1.0, _always),
    ("explicit", "mass_scaling_force_limit"): (
        ("explicit",), "control", None,
        lambda sc: sc.get("explicit", {}).get("mass_scaling_target_step", 1.0) != 1.0),
}


class SceneTranslationError(ValueError):
    """The scene cannot be handed to a revision without changing its model."""


def schema_keys(source: str) -> dict[str, set[str]]:
    """Section -> key names of the ``SCHEMA`` dict literal in a schema module's source text."""
    import ast

    for node in ast.walk(ast.parse(source)):
        target = (node.targets[0] if isinstance(node, ast.Assign) else
                  node.target if isinstance(node, ast.AnnAssign) else None)
        if isinstance(target, ast.Name) and target.id == "SCHEMA" and isinstance(node.value, ast.Dict):
            return {ast.literal_eval(sk): {ast.literal_eval(k) for k in sv.keys}
                    for sk, sv in zip(node.value.keys, node.value.values)}
    raise ValueError("no SCHEMA dict literal in the source")


def revision_schema(rev: str, root: Path = ROOT) -> dict[str, set[str]]:
    """The scene schema (section -> key names) of git revision ``rev``, read with ``git show``."""
    for path in SCHEMA_FILES:
        res = subprocess.run(["git", "-C", str(root), "show", f"{rev}:{path}"], capture_output=True, text=True)
        if res.returncode == 0 and "SCHEMA" in res.stdout:
            try:
                return schema_keys(res.stdout)
            except ValueError:        # the name only imported here (98e19cb's scene.py): the next file
                continue
    raise SceneTranslationError(f"revision {rev} has no scene schema in {', '.join(SCHEMA_FILES)}")


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)               # a TOML basic string: JSON's escapes are TOML's
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def scene_for_revision(text: str, schema: dict[str, set[str]], scheme: str) -> tuple[str, list[str]]:
    """The scene ``text`` with only the keys of ``schema``; returns (TOML text, dropped keys with
    why). Raises :class:`SceneTranslationError` naming each key the revision cannot honour (module
    docstring, ``SCENE_KEYS_ADDED``)."""
    scene = tomllib.loads(text)
    out, dropped, problems = [], [], []
    for section, keys in scene.items():
        kept = []
        for key, value in keys.items():
            if key in schema.get(section, ()):
                kept.append(f"{key} = {_toml_value(value)}")
                continue
            name = f"[{section}] {key}"
            if (section, key) not in SCENE_KEYS_ADDED:
                problems.append(f"{name}: unknown to the revision and no record of what it does without it")
                continue
            schemes, kind, built_in, acts = SCENE_KEYS_ADDED[(section, key)]
            if scheme not in schemes or not acts(scene):
                dropped.append(f"{name} = {_toml_value(value)} (does not act in this {scheme} scene)")
            elif kind == "control":
                dropped.append(f"{name} = {_toml_value(value)} (numerical control: the revision's own)")
            elif built_in is not None and value == built_in:
                dropped.append(f"{name} = {_toml_value(value)} (the revision's built-in behaviour)")
            else:
                problems.append(f"{name} = {_toml_value(value)}: the revision has no such key and behaves as "
                                + ("no value of it" if built_in is None else _toml_value(built_in)))
        if kept:
            out += [f"[{section}]", *kept, ""]
    if problems:
        raise SceneTranslationError("the scene cannot be handed to this revision unchanged: " + "; ".join(problems))
    return "\n".join(out), dropped


class _Clock:
    """Exclusive CPU/wall time per phase: a wrapped call pauses the phase that called it."""

    def __init__(self):
        self.cpu = defaultdict(float)
        self.wall = defaultdict(float)
        self.stack = []

    def wrap(self, phase, fn):
        clock = self

        def timed(*a, **k):
            c0, w0 = time.process_time(), time.perf_counter()
            clock.stack.append([0.0, 0.0])
            try:
                return fn(*a, **k)
            finally:
                dc, dw = time.process_time() - c0, time.perf_counter() - w0
                inner = clock.stack.pop()
                clock.cpu[phase] += dc - inner[0]
                clock.wall[phase] += dw - inner[1]
                if clock.stack:
                    clock.stack[-1][0] += dc
                    clock.stack[-1][1] += dw
        timed.__wrapped__ = fn
        return timed


class _TimedFactor:
    """A factorization whose ``solve`` is timed (SuperLU's methods cannot be wrapped in place)."""

    def __init__(self, inner, solve):
        self._inner, self.solve = inner, solve

    def __getattr__(self, name):
        return getattr(self._inner, name)


def _patch_factorization(clock, phase, module):
    """Time ``PressureProjection.lu.solve``: the factorization is wrapped as the object is built."""
    cls = getattr(module, "PressureProjection", None)
    if cls is None:
        return []
    init = cls.__init__

    def __init__(self, *a, **k):
        init(self, *a, **k)
        self.lu = _TimedFactor(self.lu, clock.wrap(phase, self.lu.solve))
    cls.__init__ = __init__
    return ["pfem_skfem.fem.pressure:PressureProjection.lu.solve"]


def _patch(clock, scheme):
    """Wrap the phase callables that exist in the imported code; return the names wrapped."""
    found = []
    for phase, names in PHASES[scheme].items():
        for name in names:
            mod_name, attr = name.split(":")
            try:
                obj = importlib.import_module(mod_name)
            except ImportError:
                continue
            *path, last = attr.split(".")
            if attr == "PressureProjection.lu":
                found += _patch_factorization(clock, phase, obj)
                continue
            for p in path:
                obj = getattr(obj, p, None)
            if obj is None or not hasattr(obj, last):
                continue
            setattr(obj, last, clock.wrap(phase, getattr(obj, last)))
            found.append(name)
    return found


def measure(checkpoint: Path, scheme: str, steps: int, scene_path: Path | None = None,
            newton: dict | None = None) -> dict:
    """Time ``steps`` steps of ``scheme`` from the checkpoint with the importable ``pfem_skfem``,
    the scene ``scene_path`` (default: the checkpoint's ``scene.toml``); ``newton`` edits the
    implicit integrator's :class:`NewtonOptions` (fields without a scene key, e.g. ``krylov``)."""
    import numpy as np
    import pfem_skfem
    from pfem_skfem.cutting import CuttingRun, parse_scene
    from pfem_skfem.cutting.run import checkpoint as ckio

    ck = ckio.read_checkpoint(checkpoint)
    scene = parse_scene(Path(scene_path or checkpoint.parent / "scene.toml").read_text())
    clock = _Clock()
    found = _patch(clock, scheme)
    with tempfile.TemporaryDirectory() as tmp:
        # a revision that checks what a resumed folder has lost since its checkpoint
        # (folder.lost_outputs) gets the run folder as the checkpoint left it (force log, frames);
        # an older one an empty folder (it would read a force log of today's format as its own)
        folder = Path(tmp) / "run"
        try:
            from pfem_skfem.cutting.run.folder import lost_outputs  # noqa: F401
            shutil.copytree(checkpoint.parent, folder,
                            ignore=shutil.ignore_patterns("checkpoint.npz", ".pfem_skfem_lock"))
        except ImportError:
            folder.mkdir()
        run = CuttingRun(scene, folder, scheme=scheme, progress=False, _resume=ck)
        run.travel_total = float("inf")                  # the checkpoint may be at the scene's end
        if newton:
            from dataclasses import replace
            run.integrator.options = replace(run.integrator.options, **newton)
        # warm-up: numba compilation or cache loading, first factorizations
        for _ in range(10 if scheme == "explicit" else 1):
            run._advance()
        for d in (clock.cpu, clock.wall):
            d.clear()
        it0 = run.c.newton_iterations
        steps0 = run.c.step
        # the integrator's own counters where it has them (no remesh while timed: one integrator)
        counts0 = {k: getattr(run.integrator, k, None) for k in ("factorizations", "krylov_iterations")}
        c0, w0 = time.process_time(), time.perf_counter()
        for _ in range(steps):
            run._advance()
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        n = run.c.step - steps0                          # sub-steps of cut implicit steps included
        from pfem_skfem.contact import tool_forces
        Fc, Ff = tool_forces(run.state.contact_force)
        counts = {k: None if v is None else (getattr(run.integrator, k) - v) / max(run.c.step - steps0, 1)
                  for k, v in counts0.items()}
        factorization_ms = superlu_factorization_ms(run) if scheme == "implicit" else None
    phases = {k: {"cpu_ms": 1e3 * clock.cpu[k] / n, "wall_ms": 1e3 * clock.wall[k] / n}
              for k in PHASES[scheme] if k in clock.cpu}
    phases["other"] = {"cpu_ms": 1e3 * cpu / n - sum(v["cpu_ms"] for v in phases.values()),
                       "wall_ms": 1e3 * wall / n - sum(v["wall_ms"] for v in phases.values())}
    return {"scheme": scheme, "steps": n, "cpu_ms_per_step": 1e3 * cpu / n,
            "wall_ms_per_step": 1e3 * wall / n,
            "newton_iterations": (run.c.newton_iterations - it0) / n if scheme == "implicit" else None,
            "factorizations_per_step": counts["factorizations"],
            "krylov_iterations_per_step": counts["krylov_iterations"],
            "particles": int(run.state.x.shape[0]), "triangles": int(run.triangles.shape[0]),
            "Fc_N_per_mm": float(Fc), "Ff_N_per_mm": float(Ff), "phases": phases, "timed": found,
            "superlu_factorization_ms": factorization_ms,
            "package": str(Path(pfem_skfem.__file__).parent)}


def superlu_factorization_ms(run, repeat: int = 3) -> float | None:
    """CPU ms of one SuperLU factorization of the Newton matrix at the run's state (the yardstick
    of issue 27: ``permc_spec="MMD_AT_PLUS_A"`` (its ordering included), SymmetricMode, diagonal
    pivots, one thread; the median of
    ``repeat``), or None where the code under test lacks the integrator internals it reads
    (an older revision)."""
    import numpy as np
    import scipy.sparse.linalg as spla
    try:
        from pfem_skfem.fem import kinematics
        integ, s = run.integrator, run.state
        h = integ.step_size if np.isfinite(integ.step_size) else s.dt
        F_n_inv = np.linalg.inv(kinematics.relative_deformation_gradient(integ.grads_X, s.x, integ.t))
        ev = integ._evaluate(s, s.x, s.p, h, s.t + h, F_n_inv)
        A = integ._tangent(ev, h).tocsc()
    except Exception:                                    # not this revision's internals
        return None
    times = []
    for _ in range(repeat):
        c0 = time.process_time()
        # diagonal pivots, as the project's SuperLU path (direct_solver._splu_factors): the u–p
        # matrix is positive real; partial pivoting would undo the symmetric fill-reducing order
        spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, relax=4, panel_size=4,
                  options=dict(SymmetricMode=True))
        times.append(1e3 * (time.process_time() - c0))
    return sorted(times)[len(times) // 2]


def _worker(args):
    ck = {"explicit": args.checkpoint, "implicit": args.checkpoint_implicit}
    scenes = {"explicit": args.scene_explicit, "implicit": args.scene_implicit}
    out = {s: measure(ck[s], s, n, scenes[s]) for s, n in
           (("explicit", args.steps_explicit), ("implicit", args.steps_implicit)) if n > 0}
    print(json.dumps(out))


def _single_thread_env(pythonpath: Path) -> dict:
    env = dict(os.environ)
    env.update(PYTHONPATH=str(pythonpath), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
               MKL_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    return env


def _run_worker(code_root: Path, args, scenes: dict | None = None) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", "--checkpoint", str(args.checkpoint),
           "--checkpoint-implicit", str(args.checkpoint_implicit), "--steps-explicit", str(args.steps_explicit), "--steps-implicit", str(args.steps_implicit)]
    for scheme, path in (scenes or {}).items():
        cmd += [f"--scene-{scheme}", str(path)]
    res = subprocess.run(cmd, env=_single_thread_env(code_root), capture_output=True, text=True)
    if res.returncode != 0:
        sys.stderr.write(res.stderr)
        raise SystemExit(f"measurement with the code at {code_root} failed")
    return json.loads(res.stdout.strip().splitlines()[-1])


def _summary(m: dict) -> dict:
    ex, im = m.get("explicit"), m.get("implicit")
    return {
        "explicit_ms_per_step": ex and {"cpu": ex["cpu_ms_per_step"], "wall": ex["wall_ms_per_step"]},
        "implicit_ms_per_step": im and {"cpu": im["cpu_ms_per_step"], "wall": im["wall_ms_per_step"]},
        "newton_iterations": im and im["newton_iterations"],
        "factorizations_per_step": im and im.get("factorizations_per_step"),
        "krylov_iterations_per_step": im and im.get("krylov_iterations_per_step"),
        "superlu_factorization_ms": im and im.get("superlu_factorization_ms"),
        "implicit_step_in_factorizations": im and im.get("superlu_factorization_ms") and (
            im["cpu_ms_per_step"] / im["superlu_factorization_ms"]),
        "particles": (ex or im)["particles"],
        "triangles": (ex or im)["triangles"],
        "phases": {s: v["phases"] for s, v in m.items()},
        "forces_last_step_N_per_mm": {s: [v["Fc_N_per_mm"], v["Ff_N_per_mm"]] for s, v in m.items()},
    }


def _table(cur: dict, base: dict | None, out=sys.stdout):
    for s in cur["phases"]:
        print(f"\n{s}: ms per step (CPU / wall)" + ("   baseline   ratio (CPU)" if base else ""), file=out)
        ph = cur["phases"][s]
        names = list(ph) + ([k for k in base["phases"][s] if k not in ph] if base else [])
        for k in names:
            c = ph.get(k, {"cpu_ms": 0.0, "wall_ms": 0.0})
            line = f"  {k:16s} {c['cpu_ms']:9.3f} / {c['wall_ms']:9.3f}"
            if base:
                b = base["phases"][s].get(k, {"cpu_ms": 0.0, "wall_ms": 0.0})
                r = b["cpu_ms"] / c["cpu_ms"] if c["cpu_ms"] > 1e-9 else float("nan")
                line += f"   {b['cpu_ms']:9.3f} / {b['wall_ms']:9.3f}   {r:6.2f}"
            print(line, file=out)
        key = f"{s}_ms_per_step"
        line = f"  {'per step':16s} {cur[key]['cpu']:9.3f} / {cur[key]['wall']:9.3f}"
        if base:
            line += (f"   {base[key]['cpu']:9.3f} / {base[key]['wall']:9.3f}   "
                     f"{base[key]['cpu'] / cur[key]['cpu']:6.2f}")
        print(line, file=out)
    print(f"\nparticles {cur['particles']}, triangles {cur['triangles']}, Newton iterations per step "
          f"{cur['newton_iterations']}" + (f" (baseline {base['newton_iterations']})" if base else "")
          + f", factorizations per step {cur.get('factorizations_per_step')}"
          + (f" (baseline {base.get('factorizations_per_step')})" if base else ""), file=out)
    if cur.get("superlu_factorization_ms"):
        print(f"one SuperLU factorization of the Newton matrix (MMD_AT_PLUS_A, SymmetricMode): "
              f"{cur['superlu_factorization_ms']:.1f} ms CPU; the implicit step costs "
              f"{cur['implicit_step_in_factorizations']:.2f} of them", file=out)


def _baseline_scenes(rev: str, wt: Path, args) -> tuple[dict, list[str]]:
    """Each scheme's checkpoint scene translated to ``rev``'s schema, written into the baseline
    worktree ``wt``; returns ({scheme: path}, the dropped keys). Exits naming the keys ``rev``
    cannot honour."""
    schema = revision_schema(rev)
    scenes, dropped = {}, []
    for scheme, ck, n in (("explicit", args.checkpoint, args.steps_explicit),
                          ("implicit", args.checkpoint_implicit, args.steps_implicit)):
        if n <= 0:
            continue
        try:
            text, gone = scene_for_revision((ck.parent / "scene.toml").read_text(), schema, scheme)
        except SceneTranslationError as err:
            raise SystemExit(f"--baseline {rev}, {scheme}: {err}") from None
        path = wt / f"bench_scene_{scheme}.toml"
        path.write_text(text)
        scenes[scheme] = path
        dropped += [f"{scheme}: {g}" for g in gone]
    return scenes, dropped


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the JSON summary")
    ap.add_argument("--baseline", metavar="REV", help="also measure the code at git revision REV")
    ap.add_argument("--steps", type=int, default=None, help="steps per scheme (default 200 explicit, 5 implicit)")
    ap.add_argument("--steps-explicit", type=int, default=200)
    ap.add_argument("--steps-implicit", type=int, default=5)
    ap.add_argument("--checkpoint", type=Path, default=CHECKPOINT, help="state the explicit scheme starts from")
    ap.add_argument("--checkpoint-implicit", type=Path, default=CHECKPOINT_IMPLICIT,
                    help="state the implicit scheme starts from")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--scene-explicit", type=Path, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--scene-implicit", type=Path, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.steps is not None:
        args.steps_explicit = args.steps_implicit = args.steps
    if args.worker:
        return _worker(args)
    for scheme, ck, n in (("explicit", args.checkpoint, args.steps_explicit),
                          ("implicit", args.checkpoint_implicit, args.steps_implicit)):
        if n > 0 and not ck.is_file():
            sys.path.insert(0, str(HERE))
            from cut_checkpoint import generate
            print(f"generating {ck} with the {scheme} scheme (once, ~10-15 min)", file=sys.stderr)
            generate(ck.parent, scheme=scheme)
    cur = _summary(_run_worker(ROOT, args))
    base = None
    if args.baseline:
        rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", args.baseline], check=True,
                             capture_output=True, text=True).stdout.strip()
        wt = HERE / "results" / f"baseline-{rev}"
        if not (wt / "pfem_skfem").is_dir():
            shutil.rmtree(wt, ignore_errors=True)
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt), rev],
                           check=True, capture_output=True)
        scenes, dropped = _baseline_scenes(rev, wt, args)
        for line in dropped:
            print(f"baseline {rev}: dropped {line}", file=sys.stderr)
        base = _summary(_run_worker(wt, args, scenes))
        base["scene_keys_dropped"] = dropped
    # with --json, stdout is the JSON object alone; the table goes to stderr
    _table(cur, base, sys.stderr if args.json else sys.stdout)
    if args.json:
        out = dict(cur)
        if base:
            out["baseline"] = dict(base, rev=args.baseline)
            out["ratios"] = {
                f"{s}_{k}": base[f"{s}_ms_per_step"][k] / cur[f"{s}_ms_per_step"][k]
                for s in ("explicit", "implicit") if cur[f"{s}_ms_per_step"] and base[f"{s}_ms_per_step"]
                for k in ("cpu", "wall")}
        print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
