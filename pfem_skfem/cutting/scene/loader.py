"""A cutting scene as data: a TOML file, validated on load, that says everything a run models.

Every key has a type, a unit (in its name: ``_mm``, ``_m_s``, ``_K``, …), an allowed range and a
default or "required". Unknown keys, missing required keys, wrong types and out-of-range values
raise :class:`SceneError` naming the key and the allowed range before any work starts, and so
do scenes that would run to an empty or null result
(:func:`~pfem_skfem.cutting.scene.meaning.check_meaning`). The shipped examples
(``validation/scenes/*.toml``, ``pfem_skfem/scenes/demo.toml``) comment every key.

A :class:`Scene` is typed and immutable: one frozen dataclass per section
(:mod:`.sections`, generated from the schema), read as ``scene.mesh.h_min_mm``; an edit is
:meth:`Scene.replace`, which validates the edited scene exactly as :func:`parse_scene` does and
returns a new one. The absolute values derived from the keys (κ, tolerances, V in mm/s, the
nominal implicit step, …) are :attr:`Scene.derived` (:mod:`.derived`).

The scene is converted to the core's units (docs/physics.md §2: mm, s, N, MPa, K, t/mm³) here and only
here: cutting speed m/s → mm/s, density kg/m³ → t/mm³, conductivity W/(m·K) = N/(s·K).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from ...material import AISI_4340, JohnsonCook
from ...contact import Tool
from ...io import read_text_input
from .derived import Derived
from .errors import SceneError
from .meaning import check_meaning
from .schema import REQUIRED, SCHEMA, Key
from .sections import (SECTIONS, CutSection, ExplicitSection, ImplicitSection, MaterialSection,
                       MeshSection, OutputSection, PhysicsSection, RemeshSection, SceneSection,
                       SchemeSection, ToolSection, WorkpieceSection, section_dict)

__all__ = ["SceneError", "Scene", "load_scene", "parse_scene", "demo_scene_path", "SCHEMA",
           "toml_text"]


@dataclass(frozen=True)
class Scene:
    """A validated, immutable scene: one typed section per ``[section]`` of the file.

    Built by :func:`parse_scene` / :func:`load_scene` (or :meth:`replace` of another scene),
    never from loose values: the constructor does not validate. Sections hold the file's units
    (``scene.cut.speed_m_s`` in m/s, ``scene.mesh.h_min_mm`` in mm); :attr:`derived` holds the
    absolute values in core units. The parameters are also the attributes.

    Parameters
    ----------
    scene, workpiece, material_section, tool_section, cut, scheme, physics, mesh, remesh, explicit, implicit, output : section dataclass
        The sections (:mod:`.sections`), e.g. ``scene.cut.travel_mm``. ``[material]`` and
        ``[tool]`` are ``material_section`` and ``tool_section``: ``material()`` and ``tool()``
        are the Johnson–Cook parameters and the tool they describe.
    source : str, optional
        The TOML text the scene was read from (after :meth:`replace`: the edited scene's
        :meth:`to_toml`). Not part of equality.

    See Also
    --------
    load_scene : a scene from a file.
    Scene.replace : a validated edit.
    """

    scene: SceneSection
    workpiece: WorkpieceSection
    material_section: MaterialSection
    tool_section: ToolSection
    cut: CutSection
    scheme: SchemeSection
    physics: PhysicsSection
    mesh: MeshSection
    remesh: RemeshSection
    explicit: ExplicitSection
    implicit: ImplicitSection
    output: OutputSection
    source: str = field(default="", compare=False, repr=False)

    # ------------------------------------------------------------------ construction, edits

    @classmethod
    def _of(cls, data: Mapping, source: str = "") -> "Scene":
        """The Scene of nested ``data`` that has passed every check (no validation here)."""
        return cls(**{_FIELD[s]: SECTIONS[s](**{k: (tuple(v) if isinstance(v, list) else v)
                                                 for k, v in data[s].items()})
                      for s in SCHEMA}, source=source)

    @classmethod
    def from_dict(cls, data: Mapping, source: str | None = None) -> "Scene":
        """A validated Scene from nested ``data`` (``{section: {key: value}}`` in the file's
        units, missing keys taking their defaults), checked exactly as :func:`parse_scene`
        checks a file. ``source`` defaults to the scene's :meth:`to_toml`."""
        text = toml_text(data)
        return parse_scene(text) if source is None else dataclasses.replace(parse_scene(text),
                                                                              source=source)

    def section(self, name: str):
        """The section named as in the file (``"tool"``, ``"mesh"``, …)."""
        if name not in SCHEMA:
            raise SceneError(f"unknown section [{name}]{_did_you_mean(name, SCHEMA)}; allowed: {', '.join(SCHEMA)}")
        return getattr(self, _FIELD[name])

    def replace(self, **sections: Mapping) -> "Scene":
        """A new scene with some keys changed, validated as a whole before it is returned.

        Parameters
        ----------
        **sections
            ``section={key: value, ...}`` in the file's units, e.g.
            ``scene.replace(cut={"travel_mm": 0.05}, output={"steady_window_mm": [0.025, 0.05]})``.
            ``None`` resets a key whose default is ``None`` (a material key to its preset, the
            steady window to its default).

        Returns
        -------
        Scene
            The edited scene; its ``source`` is its :meth:`to_toml`. This scene is unchanged.

        Raises
        ------
        SceneError
            For an unknown section or key, a bad value (naming the key and its allowed range),
            a broken cross-key rule or a scene that would run to a null result
            (:func:`~.meaning.check_meaning`): every check :func:`parse_scene` makes.
        """
        data = self.to_dict()
        problems: list[str] = []
        for name, edits in sections.items():
            if name not in SCHEMA:
                problems.append(f"unknown section [{name}]{_did_you_mean(name, SCHEMA)}; "
                                f"allowed: {', '.join(SCHEMA)}")
                continue
            if dataclasses.is_dataclass(edits):
                edits = section_dict(edits)
            if not isinstance(edits, Mapping):
                problems.append(f"[{name}] edits must be a mapping of key = value, got {edits!r}")
                continue
            for key, value in edits.items():
                spec = SCHEMA[name].get(key)
                if spec is None:
                    problems.append(f"unknown key [{name}] {key}{_did_you_mean(key, SCHEMA[name])}; "
                                    f"allowed: {', '.join(SCHEMA[name])}")
                    continue
                if value is None and spec.default is None:
                    data[name][key] = None
                    continue
                if isinstance(value, tuple):
                    value = list(value)
                data[name][key] = _collect(problems, _check_value, name, key, spec, value)
        if problems:
            raise SceneError.of(problems)
        return _validated(data, "")._with_source()

    def _with_source(self) -> "Scene":
        return dataclasses.replace(self, source=self.to_toml())

    def to_dict(self) -> dict:
        """The scene as a fresh nested plain dict ``{section: {key: value}}`` (file's units;
        lists for list keys): for :meth:`to_toml`, study overrides, hashing."""
        return {s: section_dict(getattr(self, _FIELD[s])) for s in SCHEMA}

    # ------------------------------------------------------------------ derived

    @functools.cached_property
    def derived(self) -> Derived:
        """The absolute values derived from the keys, in core units (:class:`~.derived.Derived`)."""
        return Derived.of(self)

    @property
    def name(self) -> str:
        """``[scene] name``: the run folder's name."""
        return self.scene.name

    @property
    def speed(self) -> float:
        """Cutting speed V in mm/s (:attr:`Derived.speed <.derived.Derived.speed>`)."""
        return self.derived.speed

    @property
    def steady_window(self) -> tuple[float, float]:
        """Travel window (a, b) of the steady force in mm
        (:attr:`Derived.steady_window <.derived.Derived.steady_window>`)."""
        return self.derived.steady_window

    def tool(self) -> Tool:
        """The tool at t = 0: ``cut.start_gap_mm`` (the true distance between the two bodies) right
        of the workpiece, its lowest point at the depth of cut, moving at the speed.

        A gap measured at the rake tangent point would put a negative-rake tool inside the
        workpiece (its rake face leans over the corner) and a tool whose radius exceeds the depth
        of cut far from it (only its arc faces the corner); the tool is instead slid along x until
        :meth:`~pfem_skfem.contact.Tool.distance_to_polygon` of the workpiece outline equals the
        gap (to round-off). For rake 0 with R < d the rake-tangent placement is already exact and
        is kept bit for bit.
        """
        tl, cut = self.tool_section, self.cut
        R, rake, gap = tl.radius_mm, tl.rake_angle_deg, cut.start_gap_mm
        length, height, d = self.workpiece.length_mm, self.workpiece.height_mm, cut.depth_mm
        speed = 1000.0 * cut.speed_m_s       # not self.speed: derived needs the material only

        def at(x_c):
            return Tool.from_cut(height, d, x_c, rake_angle=rake, flank_angle=tl.flank_angle_deg,
                                 radius=R, speed=speed)

        outline = self.workpiece_outline()
        x_c = length + gap + R * math.cos(math.radians(rake))   # rake tangent point `gap` away
        if abs(at(x_c).distance_to_polygon(outline) - gap) <= 1e-13:
            return at(x_c)
        from scipy.optimize import brentq

        # the distance grows with x_c: at L − d/2 the lowest point is inside the workpiece, and
        # beyond L + gap + R + face length every tool point is more than `gap` right of it
        lo, hi = length - 0.5 * d, length + gap + R + at(x_c).length + 1.0
        x_c = brentq(lambda x: at(x).distance_to_polygon(outline) - gap, lo, hi,
                     xtol=1e-15, rtol=8.9e-16, maxiter=200)
        return at(x_c)

    def workpiece_outline(self):
        """Corners of the workpiece at t = 0, counter-clockwise from the origin, shape (4, 2) mm."""
        L, H = self.workpiece.length_mm, self.workpiece.height_mm
        return [(0.0, 0.0), (L, 0.0), (L, H), (0.0, H)]

    def material(self) -> JohnsonCook:
        """The Johnson–Cook parameters in core units (preset with the scene's overrides)."""
        m = self.material_section
        base = _preset(m.preset)
        over = {}
        direct = {"E_MPa": "E", "nu": "nu", "A_MPa": "A", "B_MPa": "B", "n": "n", "C": "C", "m": "m",
                  "eps_rate0_1_s": "eps_rate0", "T_melt_K": "T_melt", "T_room_K": "T_room",
                  "eta_p": "eta_p", "conductivity_W_mK": "conductivity"}
        for key, attr in direct.items():
            if getattr(m, key) is not None:
                over[attr] = float(getattr(m, key))
        if m.density_kg_m3 is not None:
            over["density"] = m.density_kg_m3 * 1e-12       # kg/m³ → t/mm³
        density = over.get("density", base.density)
        if m.specific_heat_J_kgK is not None:
            # c_p in J/(kg K) = 1e6 mm²/(s² K); ρ c_p in N/(mm² K)
            over["rho_cp"] = density * m.specific_heat_J_kgK * 1e6
        elif "density" in over:
            over["rho_cp"] = density * base.specific_heat
        mat = base.replace(**over) if over else base
        if not self.physics.rate_dependent:
            mat = mat.rate_independent()
        if not self.physics.conduction:
            # adiabatic: the plastic heat stays where it is made (the heat step keeps its source
            # and capacity; with k = 0 its stable step is unbounded, so it is never sub-cycled)
            mat = mat.replace(conductivity=0.0)
        return mat

    def to_toml(self) -> str:
        """The scene as TOML, every key (:func:`toml_text` of :meth:`to_dict`).

        Written beside a run's outputs (``scene.toml``) so that ``resume`` runs exactly what ran;
        :func:`parse_scene` of it gives back an equal scene.
        """
        return toml_text(self.to_dict())


def _preset(name: str) -> JohnsonCook:
    """The material preset ``[material] preset`` names (the schema allows only these)."""
    return {"AISI_4340": AISI_4340}[name]


#: file section name → Scene field (``[tool]`` and ``[material]`` leave ``tool()``/``material()``)
_FIELD = {s: {"tool": "tool_section", "material": "material_section"}.get(s, s) for s in SCHEMA}


def toml_text(data: Mapping) -> str:
    """Nested ``{section: {key: value}}`` as scene TOML, keys with value ``None`` left out
    (they take their default when read). Not validated: :func:`parse_scene` of it does that."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines = [f"# scene written by pfem_skfem (every key; units in the names)"]
    for section, keys in data.items():
        lines.append(f"\n[{section}]")
        for key, v in keys.items():
            if v is not None:
                lines.append(f"{key} = {value(v)}")
    return "\n".join(lines) + "\n"


def _check_value(section: str, key: str, spec: Key, value):
    where = f"[{section}] {key}"
    if spec.kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if spec.kind is list:
        if not (isinstance(value, list) and len(value) == 2
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
            raise SceneError(f"{where} must be a list of two numbers [a, b], got {value!r}")
        if not value[0] < value[1]:
            raise SceneError(f"{where} must satisfy a < b, got {value!r}")
        return [float(v) for v in value]
    if not isinstance(value, spec.kind) or (spec.kind is not bool and isinstance(value, bool)):
        raise SceneError(f"{where} must be {spec.allowed()}, got {value!r}")
    if spec.choices is not None and value not in spec.choices:
        raise SceneError(f"{where} must be {spec.allowed()}, got {value!r}")
    if spec.kind in (float, int):
        if not math.isfinite(value):
            raise SceneError(f"{where} must be finite, got {value!r}")
        bad_lo = spec.lo is not None and (value <= spec.lo if spec.lo_open else value < spec.lo)
        bad_hi = spec.hi is not None and (value >= spec.hi if spec.hi_open else value > spec.hi)
        if bad_lo or bad_hi:
            raise SceneError(f"{where} = {value!r} is out of range: must be {spec.allowed()}")
    return value


def parse_scene(text: str, scheme: str | None = None) -> Scene:
    """Parse and validate scene TOML text; raise :class:`SceneError` naming every problem.

    The keys are checked in two stages, each reporting all it finds at once: every section,
    key and value alone (unknown names with a "did you mean", types, ranges, missing keys), then,
    when each value is valid, the rules between keys and the scene's meaning.

    ``scheme`` ("explicit" or "implicit"), if given, replaces ``[scheme] name`` before the scene's
    meaning is checked, as the command line's ``--scheme`` does: a scene is judged for the scheme
    it will run with (e.g. the explicit-only nodal pressure element in a file that says implicit).
    """
    # a byte-order mark (editors on Windows write one) is not TOML; it says nothing: drop it
    text = text.removeprefix("\ufeff")
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"scene is not valid TOML: {err}") from None
    problems: list[str] = []      # every problem of the file, reported at once
    for section in raw:
        if section not in SCHEMA:
            problems.append(f"unknown section [{section}]{_did_you_mean(section, SCHEMA)}; "
                            f"allowed: {', '.join(SCHEMA)}")
        elif not isinstance(raw[section], dict):
            problems.append(f"[{section}] must be a table")
    data: dict = {}
    for section, keys in SCHEMA.items():
        given = raw.get(section, {})
        given = given if isinstance(given, dict) else {}
        for key in given:
            if key not in keys:
                problems.append(f"unknown key [{section}] {key}{_did_you_mean(key, keys)}; "
                                f"allowed: {', '.join(keys)}")
        data[section] = {}
        for key, spec in keys.items():
            if key in given:
                data[section][key] = _collect(problems, _check_value, section, key, spec, given[key])
            elif (section, key) == ("scheme", "name") and scheme is not None:
                data[section][key] = scheme          # given by the caller (--scheme): checked below
            elif spec.default is REQUIRED:
                problems.append(f"missing required key [{section}] {key} ({spec.allowed()}: "
                                f"{spec.doc})")
            else:
                data[section][key] = spec.default
    if scheme is not None:
        data["scheme"]["name"] = _collect(problems, _check_value, "scheme", "name",
                                          SCHEMA["scheme"]["name"], scheme)
    if problems:
        raise SceneError.of(problems)
    return _validated(data, text)


def _validated(data: dict, source: str) -> Scene:
    """The Scene of ``data`` (every key present, each value checked): the cross-key rules, the
    name, the material and the meaning checked — the part :func:`parse_scene` and
    :meth:`Scene.replace` share."""
    problems = list(_cross_key_problems(data))
    try:
        _check_name(data["scene"]["name"])
    except SceneError as err:
        problems.append(str(err))
    if problems:
        raise SceneError.of(problems)
    scene = Scene._of(data, source)
    m = data["material"]
    if m["T_room_K"] is not None:
        T_melt = m["T_melt_K"] if m["T_melt_K"] is not None else _preset(m["preset"]).T_melt
        if m["T_room_K"] >= T_melt:
            source = "" if m["T_melt_K"] is not None else f" (the {m['preset']} preset's)"
            raise SceneError(f"[material] T_room_K = {m['T_room_K']!r} must be below T_melt_K = "
                             f"{T_melt!r}{source}: the Johnson–Cook softening (T − T_room)/(T_melt "
                             f"− T_room) needs T_room < T_melt")
    try:
        scene.material()
    except ValueError as err:
        raise SceneError(f"[material] {err}") from None
    # the rules on what a scene means (results within the travel, strength, reach) live with the
    # other checks made before a run; imported here as preflight imports this module
    check_meaning(scene)
    return scene


def _cross_key_problems(data: dict):
    """The rules between keys of valid values (each key alone was checked): one message each."""
    d = data["cut"]["depth_mm"]
    mesh, height = data["mesh"], data["workpiece"]["height_mm"]
    if d >= height:
        yield (f"[cut] depth_mm = {d} must be smaller than [workpiece] height_mm = {height}")
    if mesh["fine_depth_mm"] < d:
        yield (f"[mesh] fine_depth_mm = {mesh['fine_depth_mm']} must be >= [cut] depth_mm = {d} "
               f"(the cut layer must be finely meshed)")
    if mesh["fine_depth_mm"] > height:
        yield "[mesh] fine_depth_mm must be <= [workpiece] height_mm"
    if mesh["spacing_coarse_mm"] < mesh["spacing_fine_mm"]:
        yield "[mesh] spacing_coarse_mm must be >= spacing_fine_mm"
    if mesh["h_min_mm"] >= mesh["spacing_fine_mm"]:
        yield (f"[mesh] h_min_mm = {mesh['h_min_mm']} must be < spacing_fine_mm "
               f"= {mesh['spacing_fine_mm']}")
    if data["cut"]["travel_mm"] >= data["workpiece"]["length_mm"]:
        yield "[cut] travel_mm must be smaller than [workpiece] length_mm"


def _collect(problems: list[str], check, *args):
    """``check(*args)``, or None with its SceneError's message appended to ``problems``."""
    try:
        return check(*args)
    except SceneError as err:
        problems.extend(err.problems)
        return None


_SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


def _did_you_mean(name: str, known) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``known`` to a misspelt ``name`` (or ``""``)."""
    import difflib

    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _check_name(name: str) -> None:
    """The scene name becomes a folder under ``runs/``: no separators, no leading dot."""
    if not _SAFE_NAME.fullmatch(name):
        raise SceneError(f"[scene] name = {name!r} is not allowed: must be 1-64 letters, digits, "
                         f"'_', '-' or '.', starting with a letter or digit (it names the run folder)")


def load_scene(path: str | Path, scheme: str | None = None) -> Scene:
    """Read and validate a scene file.

    Parameters
    ----------
    path : str or Path
        The scene: a UTF-8 TOML text file, every key of which is in :data:`SCHEMA` (the shipped
        example, :func:`demo_scene_path`, comments each). Keys carry their unit in their name
        (``speed_m_s`` in m/s, ``h_min_mm`` in mm); keys the file leaves out take their defaults.
    scheme : {None, "explicit", "implicit"}, optional
        Replaces ``[scheme] name`` before the scene's meaning is checked, as the command line's
        ``--scheme`` does (a scene is judged for the scheme it will run with). None keeps the
        file's.

    Returns
    -------
    Scene
        The validated, immutable scene; its ``source`` is the file's text.

    Raises
    ------
    SceneError
        If the path is not a readable UTF-8 text file, the text is not TOML, or a section, key,
        value or cross-key rule is wrong (the message names the key and what is allowed): every
        check of :func:`parse_scene`.

    See Also
    --------
    parse_scene : the same from TOML text.
    Scene.replace : a validated edit of a loaded scene.
    """
    text = read_text_input(path, "scene", SceneError)
    try:
        return parse_scene(text, scheme)
    except SceneError as err:           # which file, for a user with several
        raise SceneError(f"{path}: {err}", err.problems) from None


def demo_scene_path() -> Path:
    """Path of the shipped demo scene (a coarse cut that runs in about a minute)."""
    return Path(str(resources.files("pfem_skfem") / "scenes" / "demo.toml"))
