"""A scene: the TOML file of one cut, read, validated and typed.

* :mod:`.schema` — every key: type, unit, range, default (the single source of keys);
* :mod:`.errors` — :class:`SceneError`, the error that names the key;
* :mod:`.meaning` — what a scene means: refusals of scenes that would run to a null result, warnings;
* :mod:`.sections` — one frozen dataclass per section, generated from the schema;
* :mod:`.derived` — :class:`Derived`, the absolute values derived from the keys, computed once;
* :mod:`.loader` — :class:`Scene` (typed, immutable, :meth:`Scene.replace` validates an edit),
  :func:`load_scene`, :func:`parse_scene`.
"""

from .errors import SceneError
from .schema import REQUIRED, SCHEMA, Key
from .meaning import check_formulation, check_meaning, scene_warnings
from .sections import SECTIONS, key_of
from .derived import Derived
from .loader import Scene, demo_scene_path, load_scene, parse_scene, toml_text

__all__ = ["check_formulation", "check_meaning", "demo_scene_path", "Derived", "Key", "key_of",
           "load_scene", "parse_scene", "REQUIRED", "Scene", "scene_warnings", "SceneError", "SCHEMA",
           "SECTIONS", "toml_text"]
