"""The typed sections of a scene: one frozen dataclass per section of :data:`~.schema.SCHEMA`,
generated from it, so the schema stays the single source of keys, types, units and ranges.

Each field is named as its key (the unit is in the name: ``h_min_mm``, ``speed_m_s``, …), typed
from :attr:`~.schema.Key.kind` (``float | None`` where the default is ``None``: a material key
left to its preset, a steady window left to the default) and carries its
:class:`~.schema.Key` in its metadata (``fields(MeshSection)[i].metadata["key"]``, or
:func:`key_of`), so a section can say its units, documentation and allowed range. A list key
(``[output] steady_window_mm``) is held as a tuple: a section is immutable to its values.

A section is built only by :class:`~.loader.Scene` from validated values; an edit goes through
:meth:`~.loader.Scene.replace`, which validates the edited scene as a whole.
"""

from __future__ import annotations

import dataclasses
from typing import Optional

from .schema import SCHEMA, Key

__all__ = ["SECTIONS", "key_of", "section_dict",
           "SceneSection", "WorkpieceSection", "MaterialSection", "ToolSection", "CutSection",
           "SchemeSection", "PhysicsSection", "MeshSection", "RemeshSection", "ExplicitSection",
           "ImplicitSection", "OutputSection"]


def _field_type(spec: Key):
    if spec.kind is list:
        kind = tuple[float, float]
    else:
        kind = spec.kind
    return Optional[kind] if spec.default is None else kind


def _section(section: str) -> type:
    """The frozen dataclass of ``section``: one field per key of ``SCHEMA[section]``, in order."""
    name = section.capitalize() + "Section"
    fields = [(key, _field_type(spec), dataclasses.field(metadata={"key": spec}))
              for key, spec in SCHEMA[section].items()]
    doc = (f"The ``[{section}]`` section of a scene (validated, immutable); keys, units and "
           f"ranges: ``SCHEMA[{section!r}]``.\n\n"
           + "\n".join(f"* ``{key}`` — {spec.doc} ({spec.allowed()})"
                       for key, spec in SCHEMA[section].items()))
    cls = dataclasses.make_dataclass(name, fields, frozen=True, namespace={"__doc__": doc})
    cls.__module__ = __name__           # importable (and picklable) as pfem_skfem...sections.<name>
    cls.__qualname__ = name
    return cls


SceneSection = _section("scene")
WorkpieceSection = _section("workpiece")
MaterialSection = _section("material")
ToolSection = _section("tool")
CutSection = _section("cut")
SchemeSection = _section("scheme")
PhysicsSection = _section("physics")
MeshSection = _section("mesh")
RemeshSection = _section("remesh")
ExplicitSection = _section("explicit")
ImplicitSection = _section("implicit")
OutputSection = _section("output")

#: section name → its dataclass, in the order of :data:`~.schema.SCHEMA`
SECTIONS: dict[str, type] = {
    "scene": SceneSection, "workpiece": WorkpieceSection, "material": MaterialSection,
    "tool": ToolSection, "cut": CutSection, "scheme": SchemeSection, "physics": PhysicsSection,
    "mesh": MeshSection, "remesh": RemeshSection, "explicit": ExplicitSection,
    "implicit": ImplicitSection, "output": OutputSection,
}
assert list(SECTIONS) == list(SCHEMA), "a section of SCHEMA has no dataclass"


def key_of(section, key: str) -> Key:
    """The schema :class:`~.schema.Key` of ``key`` in ``section`` (a section class or instance)."""
    for f in dataclasses.fields(section):
        if f.name == key:
            return f.metadata["key"]
    raise KeyError(key)


def section_dict(section) -> dict:
    """A section's values as a fresh plain dict in the scene file's units (tuples back to lists)."""
    return {f.name: (list(v) if isinstance(v := getattr(section, f.name), tuple) else v)
            for f in dataclasses.fields(section)}
