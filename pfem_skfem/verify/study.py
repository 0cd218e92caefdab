"""A verification on disk: a study of its mesh levels (and the step check), one case folder each.

A verification *is* a study (:mod:`pfem_skfem.cutting.study`): its folder (``--out``) holds the
study file it amounts to, ``study.toml``, beside the scene it verifies, ``scene.toml``, so that
``pfem-skfem study DIR/study.toml --out DIR`` runs the same cases; ``cases/<name>/`` is one
level's run folder, and the runner's ``results.csv`` / ``results.md`` tabulate them. Each level is
a ``[[cases]]`` group that sets both initial spacings and names the case by its h_min, as the
committed mesh studies do (``aisi4340_10_explicit_h_min_mm-0.004``); the step check is the
finest level with twice ``[implicit] steps_per_mm`` (``…_steps_per_mm-5000.0``). Rerunning a
verification in the same folder therefore skips its done levels, resumes an interrupted one, and
refuses one whose scene changed (the study runner's refusal of a changed case).

:func:`level_row` reads one case folder back: its state, mesh, steps, particles, CPU time per mm
of travel and every output (:func:`~.analysis.output_value`), with the drift of the steady
forces over their window (the noise :func:`~.analysis.analyse` discounts). Units: mm, s, N/mm, K.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from ..cutting.scene import Scene
from ..cutting.study import Study, case_state, parse_study, prepare_study, read_case
from .analysis import OUTPUTS, output_value
from .levels import Level

__all__ = ["level_row", "open_verification", "study_text", "case_name", "window_drift", "STEP_FACTOR"]

#: the step check runs the finest level with this many times the steps per mm (half the step)
STEP_FACTOR = 2.0


def _toml_float(x: float) -> str:
    return repr(float(x))          # the shortest text that reads back to the same float


def case_name(scene: Scene, scheme: str, level: Level, steps_per_mm: float | None = None) -> str:
    """The case folder name of a level (and of the step check, with its ``steps_per_mm``), as
    :func:`~pfem_skfem.cutting.study.parse_study` names the case of the group that
    :func:`study_text` writes."""
    name = f"{scene.name}_{scheme}_h_min_mm-{float(level.h_min_mm)!r}"
    if steps_per_mm is not None:
        name += f"_steps_per_mm-{float(steps_per_mm)!r}"
    return name


def _group(scheme: str, level: Level, steps_per_mm: float | None = None) -> str:
    lines = ["", f"# level k = {level.k:+d}: h_min = h_min(scene) x R^{level.k}"
             + ("; the step check: twice the steps per mm" if steps_per_mm else ""),
             "[[cases]]", 'scenes = ["scene.toml"]', f'schemes = ["{scheme}"]', "[cases.set]",
             f'"mesh.spacing_fine_mm" = {_toml_float(level.spacing_fine_mm)}',
             f'"mesh.spacing_coarse_mm" = {_toml_float(level.spacing_coarse_mm)}',
             '"output.plots" = false', "[cases.grid]",
             f'"mesh.h_min_mm" = [{_toml_float(level.h_min_mm)}]']
    if steps_per_mm is not None:
        lines.append(f'"implicit.steps_per_mm" = [{_toml_float(steps_per_mm)}]')
    return "\n".join(lines)


def study_text(scene: Scene, scheme: str, levels: list[Level], ratio: float,
               step_check: Level | None = None) -> str:
    """The study file of a verification: one ``[[cases]]`` group per level that the bounds
    allow (coarsest first), and the step check of level ``step_check`` if given."""
    head = [f"# The verification of scene {scene.name!r} ({scheme}), written by pfem-skfem verify:",
            f"# h_min and the initial spacings scaled together by R^k, R = {ratio:.12g}; the scene",
            "# itself is scene.toml beside this file. Resumable: pfem-skfem verify again, or",
            "# pfem-skfem study DIR/study.toml --out DIR.",
            "[study]", f'name = "verify_{scene.name}"',
            f'description = "solution verification of {scene.name} ({scheme}), R = {ratio:.6g}"']
    body = [_group(scheme, lv) for lv in levels if lv.refused is None]
    if step_check is not None:
        body.append(_group(scheme, step_check, STEP_FACTOR * scene.implicit.steps_per_mm))
    return "\n".join(head + body) + "\n"


def open_verification(scene: Scene, scheme: str, levels: list[Level], ratio: float, folder: Path,
                      step_check: Level | None = None) -> Study:
    """The study of a verification, its folder made or checked (the runner's refusal of a
    changed case: :class:`~pfem_skfem.cutting.study.StudyError`), ``scene.toml`` written."""
    text = study_text(scene, scheme, levels, ratio, step_check)
    with tempfile.TemporaryDirectory() as tmp:
        # the cases are validated against the scene file the study names: the folder's copy is
        # written only once the folder has accepted the study (a refused rerun leaves it alone)
        (Path(tmp) / "scene.toml").write_text(scene.to_toml())
        study = parse_study(text, tmp)
    prepare_study(study, folder)
    (folder / "scene.toml").write_text(scene.to_toml())
    return study


def window_drift(run_dir: Path, window) -> dict:
    """|mean over the first half − mean over the second half| of the raw steady forces in their
    window (N/mm): the part of a level's force that is not the mesh's. Empty without data."""
    from ..io import read_forces

    try:
        data = read_forces(run_dir / "forces.csv")
        a, b = map(float, window)
    except (OSError, ValueError, TypeError, KeyError):
        return {}
    t = data["travel_mm"]
    m = 0.5 * (a + b)
    first, second = (t >= a) & (t <= m), (t > m) & (t <= b)
    if not first.any() or not second.any():
        return {}
    return {c: float(abs(data[c][first].mean() - data[c][second].mean()))
            for c in ("Fc_N_per_mm", "Ff_N_per_mm")}


def level_row(folder: Path, name: str, level: Level) -> dict:
    """What a level's case folder holds: ``state``, ``h_min_mm`` and the spacings (mm),
    ``steps``, ``particles_start`` / ``particles_end``, ``cpu_s`` and ``cpu_s_per_mm`` (CPU s per
    mm of travel), ``outputs`` (key → value or None), ``noise`` (key → window drift) and the
    failure's ``cause``."""
    case_dir = folder / "cases" / name
    meta = read_case(case_dir)
    try:
        s = json.loads((case_dir / "run" / "summary.json").read_text())
    except (OSError, ValueError):
        s = {}
    state = case_state(case_dir)
    travel = s.get("travel_mm")
    cpu = s.get("cpu_time_s") or meta.get("cpu_s")
    done = state == "done"
    window = (s.get("steady") or {}).get("window_mm")
    return {"k": level.k, "case": name, "state": state, "h_min_mm": level.h_min_mm,
            "spacing_fine_mm": level.spacing_fine_mm, "spacing_coarse_mm": level.spacing_coarse_mm,
            "steps": s.get("steps"), "particles_start": s.get("particles_start"),
            "particles_end": s.get("particles_end"), "travel_mm": travel, "cpu_s": cpu,
            "cpu_s_per_mm": cpu / travel if done and cpu and travel else None,
            "outputs": {o.key: output_value(s, o.key) if done else None for o in OUTPUTS.values()},
            "noise": window_drift(case_dir / "run", window) if done and window else {},
            "cause": meta.get("failure")}
