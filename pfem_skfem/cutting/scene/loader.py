"""A cutting scene as data: a TOML file, validated on load, that says everything a run models.

Every key has a type, a unit (in its name: ``_mm``, ``_m_s``, ``_K``, …), an allowed range and a
default or "required". Unknown keys, missing required keys, wrong types and out-of-range values
raise :class:`SceneError` naming the key and the allowed range before any work starts, and so
do scenes that would run to an empty or null result
(:func:`~pfem_skfem.cutting.scene.meaning.check_meaning`). The shipped examples
(``validation/scenes/*.toml``, ``pfem_skfem/scenes/demo.toml``) comment every key.

The scene is converted to the core's units (docs/physics.md §2: mm, s, N, MPa, K, t/mm³) here and only
here: cutting speed m/s → mm/s, density kg/m³ → t/mm³, conductivity W/(m·K) = N/(s·K).
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ...material import AISI_4340, JohnsonCook
from ...contact import Tool
from .errors import SceneError
from .meaning import check_meaning
from .schema import REQUIRED, SCHEMA, Key

__all__ = ["SceneError", "Scene", "load_scene", "parse_scene", "demo_scene_path", "SCHEMA"]


@dataclass(frozen=True)
class Scene:
    """A validated scene: ``data[section][key]`` in the scene file's units, plus derived objects."""

    data: dict
    source: str = ""

    def __getitem__(self, section: str) -> dict:
        return self.data[section]

    @property
    def name(self) -> str:
        return self.data["scene"]["name"]

    @property
    def speed(self) -> float:
        """Cutting speed V in mm/s."""
        return 1000.0 * self.data["cut"]["speed_m_s"]

    @property
    def steady_window(self) -> tuple[float, float]:
        w = self.data["output"]["steady_window_mm"]
        travel = self.data["cut"]["travel_mm"]
        return (0.6 * travel, travel) if w is None else (float(w[0]), float(w[1]))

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
        w, tl, cut = self.data["workpiece"], self.data["tool"], self.data["cut"]
        R, rake, gap = tl["radius_mm"], tl["rake_angle_deg"], cut["start_gap_mm"]
        length, height, d = w["length_mm"], w["height_mm"], cut["depth_mm"]

        def at(x_c):
            return Tool.from_cut(height, d, x_c, rake_angle=rake, flank_angle=tl["flank_angle_deg"],
                                 radius=R, speed=self.speed)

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
        L, H = self.data["workpiece"]["length_mm"], self.data["workpiece"]["height_mm"]
        return [(0.0, 0.0), (L, 0.0), (L, H), (0.0, H)]

    def material(self) -> JohnsonCook:
        """The Johnson–Cook parameters in core units (preset with the scene's overrides)."""
        m = self.data["material"]
        base = {"AISI_4340": AISI_4340}[m["preset"]]
        over = {}
        direct = {"E_MPa": "E", "nu": "nu", "A_MPa": "A", "B_MPa": "B", "n": "n", "C": "C", "m": "m",
                  "eps_rate0_1_s": "eps_rate0", "T_melt_K": "T_melt", "T_room_K": "T_room",
                  "eta_p": "eta_p", "conductivity_W_mK": "conductivity"}
        for key, attr in direct.items():
            if m.get(key) is not None:
                over[attr] = float(m[key])
        if m.get("density_kg_m3") is not None:
            over["density"] = m["density_kg_m3"] * 1e-12       # kg/m³ → t/mm³
        density = over.get("density", base.density)
        if m.get("specific_heat_J_kgK") is not None:
            # c_p in J/(kg K) = 1e6 mm²/(s² K); ρ c_p in N/(mm² K)
            over["rho_cp"] = density * m["specific_heat_J_kgK"] * 1e6
        elif "density" in over:
            over["rho_cp"] = density * base.specific_heat
        mat = base.replace(**over) if over else base
        if not self.data["physics"]["rate_dependent"]:
            mat = mat.rate_independent()
        if not self.data["physics"]["conduction"]:
            # adiabatic: the plastic heat stays where it is made (the heat step keeps its source
            # and capacity; with k = 0 its stable step is unbounded, so it is never sub-cycled)
            mat = mat.replace(conductivity=0.0)
        return mat

    def to_toml(self) -> str:
        """The scene as TOML, from its current ``data`` (edits made in Python included).

        Written beside a run's outputs (``scene.toml``) so that ``resume`` runs exactly what ran;
        :func:`parse_scene` of it gives back the same data.
        """
        def value(v):
            if isinstance(v, bool):
                return "true" if v else "false"
            if isinstance(v, str):
                return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
            if isinstance(v, list):
                return "[" + ", ".join(value(x) for x in v) + "]"
            return repr(v)

        lines = [f"# scene written by pfem_skfem (every key; units in the names)"]
        for section, keys in self.data.items():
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
    """Parse and validate scene TOML text; raise :class:`SceneError` on the first problem.

    ``scheme`` ("explicit" or "implicit"), if given, replaces ``[scheme] name`` before the scene's
    meaning is checked, as the command line's ``--scheme`` does: a scene is judged for the scheme
    it will run with (e.g. the explicit-only nodal pressure element in a file that says implicit).
    """
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"scene is not valid TOML: {err}") from None
    for section in raw:
        if section not in SCHEMA:
            raise SceneError(f"unknown section [{section}]; allowed: {', '.join(SCHEMA)}")
        if not isinstance(raw[section], dict):
            raise SceneError(f"[{section}] must be a table")
    data: dict = {}
    for section, keys in SCHEMA.items():
        given = raw.get(section, {})
        for key in given:
            if key not in keys:
                raise SceneError(f"unknown key [{section}] {key}; allowed: {', '.join(keys)}")
        data[section] = {}
        for key, spec in keys.items():
            if key in given:
                data[section][key] = _check_value(section, key, spec, given[key])
            elif spec.default is REQUIRED:
                raise SceneError(f"missing required key [{section}] {key} ({spec.allowed()}: {spec.doc})")
            else:
                data[section][key] = spec.default
    # cross-key rules
    d = data["cut"]["depth_mm"]
    if d >= data["workpiece"]["height_mm"]:
        raise SceneError(f"[cut] depth_mm = {d} must be smaller than [workpiece] height_mm "
                         f"= {data['workpiece']['height_mm']}")
    if data["mesh"]["fine_depth_mm"] < d:
        raise SceneError(f"[mesh] fine_depth_mm = {data['mesh']['fine_depth_mm']} must be >= "
                         f"[cut] depth_mm = {d} (the cut layer must be finely meshed)")
    if data["mesh"]["fine_depth_mm"] > data["workpiece"]["height_mm"]:
        raise SceneError("[mesh] fine_depth_mm must be <= [workpiece] height_mm")
    if data["mesh"]["spacing_coarse_mm"] < data["mesh"]["spacing_fine_mm"]:
        raise SceneError("[mesh] spacing_coarse_mm must be >= spacing_fine_mm")
    if data["mesh"]["h_min_mm"] >= data["mesh"]["spacing_fine_mm"]:
        raise SceneError(f"[mesh] h_min_mm = {data['mesh']['h_min_mm']} must be < spacing_fine_mm "
                         f"= {data['mesh']['spacing_fine_mm']}")
    if data["cut"]["travel_mm"] >= data["workpiece"]["length_mm"]:
        raise SceneError("[cut] travel_mm must be smaller than [workpiece] length_mm")
    _check_name(data)
    if scheme is not None:
        data["scheme"]["name"] = _check_value("scheme", "name", SCHEMA["scheme"]["name"], scheme)
    scene = Scene(data=data, source=text)
    try:
        scene.material()
    except ValueError as err:
        raise SceneError(f"[material] {err}") from None
    # the rules on what a scene means (results within the travel, strength, reach) live with the
    # other checks made before a run; imported here as preflight imports this module
    check_meaning(scene)
    return scene


_SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")


def _check_name(data: dict) -> None:
    """The scene name becomes a folder under ``runs/``: no separators, no leading dot."""
    name = data["scene"]["name"]
    if not _SAFE_NAME.fullmatch(name):
        raise SceneError(f"[scene] name = {name!r} is not allowed: must be 1-64 letters, digits, "
                         f"'_', '-' or '.', starting with a letter or digit (it names the run folder)")


def load_scene(path: str | Path, scheme: str | None = None) -> Scene:
    """Read and validate a scene file (UTF-8 TOML text), for ``scheme`` if given (:func:`parse_scene`)."""
    path = Path(path)
    if path.is_dir():
        raise SceneError(f"scene file {path} is a directory, not a TOML file")
    if not path.is_file():
        raise SceneError(f"scene file not found: {path}")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as err:
        raise SceneError(f"scene file {path} is not UTF-8 text (byte {err.object[err.start]:#04x} at "
                         f"offset {err.start}): a scene is a TOML text file") from None
    if "\x00" in text:
        raise SceneError(f"scene file {path} holds NUL bytes: a scene is a TOML text file")
    return parse_scene(text, scheme)


def demo_scene_path() -> Path:
    """Path of the shipped demo scene (a coarse cut that runs in about a minute)."""
    return Path(str(resources.files("pfem_skfem") / "scenes" / "demo.toml"))
