"""A study as data: a TOML file of cases (scene × scheme × overrides), each case one run folder.

A study file names its cases in groups; each group is the cross product of its scenes, its
schemes and the values of its ``grid`` keys, with the ``set`` keys applied to every case::

    [study]
    name = "paper_table4"                    # the study folder is runs/<name> unless --out
    description = "Paper Table 4: both schemes, 1 mm of travel, 1-20 m/s"

    [[cases]]
    scenes = ["../scenes/aisi4340_1.toml", "../scenes/aisi4340_3.toml"]   # relative to this file
    schemes = ["explicit", "implicit"]
    [cases.set]                              # "section.key" = value, for every case of the group
    "cut.travel_mm" = 1.0
    [cases.grid]                             # "section.key" = [values]: one case per value
    "implicit.steps_per_mm" = [2500, 5000]

Every case gets a name from its scene, scheme and grid values (``aisi4340_1_explicit``,
``aisi4340_20_implicit_steps_per_mm-5000``) and a folder ``cases/<name>/`` in the study folder
(:mod:`.runner`). The scene of a case is validated when the study is read, so a bad value
is refused before any case runs.
"""

from __future__ import annotations

import itertools
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ...io import read_text_input
from ..scene import SCHEMA, Scene, SceneError, load_scene

__all__ = ["Case", "Study", "StudyError", "load_study"]

SCHEMES = ("explicit", "implicit")
_SAFE = re.compile(r"[^A-Za-z0-9_.+-]+")


class StudyError(ValueError):
    """A study file is invalid; the message names the key and what is allowed."""


@dataclass(frozen=True)
class Case:
    """One run of a study: a validated scene (with its overrides applied) and a scheme.

    Attributes
    ----------
    name : str
        Folder name of the case, unique in its study.
    scene : Scene
        The scene the case runs (overrides applied, validated).
    scheme : str
        ``"explicit"`` or ``"implicit"``.
    overrides : dict
        The ``"section.key": value`` pairs applied to the base scene (``set`` and ``grid``).
    """

    name: str
    scene: Scene
    scheme: str
    overrides: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Study:
    """The cases of a study file, in file order."""

    name: str
    description: str
    cases: tuple[Case, ...]
    text: str

    def case(self, name: str) -> Case:
        for c in self.cases:
            if c.name == name:
                return c
        raise KeyError(name)


def _edits(overrides: dict, where: str) -> dict:
    """``{"section.key": value}`` as :meth:`~pfem_skfem.cutting.scene.loader.Scene.replace`
    arguments ``{section: {key: value}}``."""
    edits: dict = {}
    for key, value in overrides.items():
        section, _, name = key.partition(".")
        if not name or section not in SCHEMA:
            raise StudyError(f"{where}: {key!r} must be 'section.key' of a scene section "
                             f"({', '.join(sorted(SCHEMA))})")
        edits.setdefault(section, {})[name] = value
    return edits


def _group_cases(group: dict, index: int, base_dir: Path) -> list[Case]:
    where = f"[[cases]] #{index + 1}"
    unknown = set(group) - {"scenes", "schemes", "set", "grid"}
    if unknown:
        raise StudyError(f"{where}: unknown key(s) {sorted(unknown)} (allowed: scenes, schemes, set, grid)")
    scenes = group.get("scenes")
    if not isinstance(scenes, list) or not scenes or not all(isinstance(s, str) for s in scenes):
        raise StudyError(f"{where}: scenes must be a non-empty list of scene file paths "
                         f"(relative to the study file)")
    schemes = group.get("schemes", list(SCHEMES))
    if not isinstance(schemes, list) or not schemes or any(s not in SCHEMES for s in schemes):
        raise StudyError(f"{where}: schemes must be a non-empty list of {SCHEMES}, got {schemes!r}")
    fixed = group.get("set", {})
    grid = group.get("grid", {})
    if not isinstance(fixed, dict) or not isinstance(grid, dict):
        raise StudyError(f"{where}: set and grid must be tables of 'section.key' = value")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise StudyError(f"{where}: grid {key!r} must be a non-empty list of values")
    cases = []
    keys = list(grid)
    for path in scenes:
        scene_path = (base_dir / path).resolve()
        try:
            base = load_scene(scene_path)
        except (SceneError, OSError) as err:
            raise StudyError(f"{where}: scene {path!r}: {err}") from err
        for scheme in schemes:
            for values in itertools.product(*(grid[k] for k in keys)):
                overrides = dict(fixed)
                overrides.update(zip(keys, values))
                edits = _edits(overrides, where)
                edits.setdefault("scheme", {})["name"] = scheme
                try:
                    # validated as a whole, exactly as parse_scene validates a file
                    scene = base.replace(**edits)
                except SceneError as err:
                    raise StudyError(f"{where}: case {base.name} {scheme} {dict(zip(keys, values))}: "
                                     f"{err}") from err
                suffix = "".join(f"_{k.partition('.')[2]}-{v}" for k, v in zip(keys, values))
                name = _SAFE.sub("-", f"{scene.name}_{scheme}{suffix}")
                cases.append(Case(name=name, scene=scene, scheme=scheme, overrides=overrides))
    return cases


def parse_study(text: str, base_dir: str | Path = ".") -> Study:
    """Read a study from TOML text; scene paths are relative to ``base_dir``."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise StudyError(f"study file is not valid TOML: {err}") from err
    head = data.get("study")
    if not isinstance(head, dict) or not isinstance(head.get("name"), str) or not head["name"]:
        raise StudyError("[study] name (a non-empty string) is required")
    if _SAFE.search(head["name"]):
        raise StudyError(f"[study] name = {head['name']!r} may hold only letters, digits and _ . + -")
    unknown = set(data) - {"study", "cases"}
    if unknown:
        raise StudyError(f"unknown section(s) {sorted(unknown)} (allowed: [study], [[cases]])")
    groups = data.get("cases")
    if not isinstance(groups, list) or not groups:
        raise StudyError("at least one [[cases]] group is required")
    cases = []
    for i, group in enumerate(groups):
        cases.extend(_group_cases(group, i, Path(base_dir)))
    names = [c.name for c in cases]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise StudyError(f"two cases would share a folder: {dup} (vary a grid key or split the groups)")
    return Study(name=head["name"], description=str(head.get("description", "")), cases=tuple(cases),
                 text=text)


def load_study(path: str | Path) -> Study:
    """Read and validate a study file (scene paths relative to the file)."""
    path = Path(path)
    return parse_study(read_text_input(path, "study", StudyError), path.parent)
