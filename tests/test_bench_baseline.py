"""``benchmarks/bench_cut.py --baseline REV``: each revision is handed a scene its schema accepts.

No cut is run: the translation is checked against the schema of the oldest revision the script
claims (d91130f) and of 2efdf3c (which refused today's ``[physics] conduction``), both read with
``git show REV:path`` as the script reads them.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OLDEST = "d91130f"        # the oldest revision bench_cut.py's docstring claims


def _bench():
    spec = importlib.util.spec_from_file_location("bench_cut", ROOT / "benchmarks" / "bench_cut.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["bench_cut"] = mod
    spec.loader.exec_module(mod)
    return mod


def _schema(bench, rev):
    ok = subprocess.run(["git", "-C", str(ROOT), "cat-file", "-e", f"{rev}^{{commit}}"], capture_output=True)
    if ok.returncode != 0:
        pytest.skip(f"revision {rev} not in this clone (shallow?)")
    return bench.revision_schema(rev)


def _full_scene_text(**edits) -> str:
    """The reference 10 m/s scene as the run writes it (every key of today's schema)."""
    from pfem_skfem.cutting import load_scene

    scene = load_scene(ROOT / "validation" / "scenes" / "aisi4340_10.toml")
    return (scene.replace(**edits) if edits else scene).to_toml()


def test_every_key_added_since_the_oldest_claimed_revision_has_a_record():
    bench = _bench()
    from pfem_skfem.cutting.scene.schema import SCHEMA

    old = _schema(bench, OLDEST)
    added = {(s, k) for s, keys in SCHEMA.items() for k in keys if k not in old.get(s, ())}
    assert added, "the schema has grown since d91130f"
    assert added <= set(bench.SCENE_KEYS_ADDED), sorted(added - set(bench.SCENE_KEYS_ADDED))


# 98e19cb: the revision issue 27 measures against (its schema in cutting/scene_schema.py, which its
# scene.py only imports)
@pytest.mark.parametrize("rev, scheme", [(OLDEST, "explicit"), ("2efdf3c", "explicit"), ("2efdf3c", "implicit"),
                                         ("98e19cb", "explicit"), ("98e19cb", "implicit")])
def test_the_translated_scene_has_only_the_revisions_keys_with_todays_values(rev, scheme):
    bench = _bench()
    schema = _schema(bench, rev)
    text = _full_scene_text()
    out, dropped = bench.scene_for_revision(text, schema, scheme)
    new, orig = tomllib.loads(out), tomllib.loads(text)
    kept = {(s, k) for s, keys in new.items() for k in keys}
    assert all(k in schema[s] for s, k in kept)
    # nothing kept changes value; every key of the scene the revision knows is kept
    assert all(new[s][k] == orig[s][k] for s, k in kept)
    assert kept == {(s, k) for s, keys in orig.items() for k in keys if k in schema.get(s, ())}
    assert len(dropped) == sum(len(keys) for keys in orig.values()) - len(kept)
    if rev == "2efdf3c":
        # the key of the failure the issue reports: dropped as the revision's built-in behaviour
        assert "[physics] conduction = true (the revision's built-in behaviour)" in dropped


def test_a_model_the_revision_cannot_compute_is_refused_by_name():
    bench = _bench()
    # d91130f has no augmented-Lagrangian contact: its implicit scheme is Eq. 86's penalty
    with pytest.raises(bench.SceneTranslationError, match=r'\[tool\] contact = "augmented".*"penalty"'):
        bench.scene_for_revision(_full_scene_text(), _schema(bench, OLDEST), "implicit")
    # a model key switched off that the revision always has on
    with pytest.raises(bench.SceneTranslationError, match=r"\[physics\] conduction = false"):
        bench.scene_for_revision(_full_scene_text(physics={"conduction": False}), _schema(bench, "2efdf3c"),
                                 "explicit")
    # penalty contact with the trapezoidal rule's impact is what d91130f computes: accepted, the
    # augmented contact's keys idle
    out, dropped = bench.scene_for_revision(_full_scene_text(tool={"contact": "penalty", "implicit_impact": "elastic"}),
                                            _schema(bench, OLDEST), "implicit")
    assert any(d.startswith("[tool] penetration_tol_mm") and "does not act" in d for d in dropped)


def test_a_key_without_a_record_is_refused():
    bench = _bench()
    text = _full_scene_text()
    schema = {s: set(keys) for s, keys in tomllib.loads(text).items()}
    schema["physics"].discard("thermal")         # a key no record says how to do without
    with pytest.raises(bench.SceneTranslationError, match=r"\[physics\] thermal: unknown to the revision"):
        bench.scene_for_revision(text, schema, "explicit")


def test_schema_keys_reads_the_literal_of_todays_schema():
    bench = _bench()
    from pfem_skfem.cutting.scene.schema import SCHEMA

    text = (ROOT / "pfem_skfem" / "cutting" / "scene" / "schema.py").read_text()
    assert bench.schema_keys(text) == {s: set(keys) for s, keys in SCHEMA.items()}
