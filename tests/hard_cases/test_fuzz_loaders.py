"""Fuzzing the loaders with hypothesis, a bounded number of examples each:
load_roster and load_image_manifest on mutated TOML text, load_scene on mutated scene text,
read_image on random and truncated bytes, load_geometry on random and truncated mesh bytes.
The only exception allowed is a ValueError with a one-line, non-empty message.
"""
from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings, strategies as st

from assets import ROSTER, SCENE, box_glb, png_bytes
from readkit.inputs.image_manifest import load_image_manifest
from readkit.inputs.roster import load_roster
from reference_shading.meshio import load_geometry
from reference_shading.scene_io import load_scene
from reference_shading.shading import model_names
from reference_shading.textures import read_image

FUZZ = settings(max_examples=40, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

# TOML fragments a mutation may splice in: values of every type, table headers, broken syntax
TOKENS = ["0", "-1", "1e400", "nan", "inf", "-inf", "true", '"x"', '""', "[]", "[1, 2]", "{}", "{ a = 1 }",
          "[[x]]", "[x]", "=", '"#GGGGGG"', '"#FF0000"', "[0, 0, 0]", "[nan, 1, 1]", "1979-05-27", "\n", '"\\u0000"',
          "'", '"', "#", "[classes.z]", "mesh = 3", 'mesh = "box.glb"', "[teams.z]", "[materials.z]", "[[rig.lights]]",
          "exponent = 0", "spp = 0", 'model = "x"', "𝛂", "\t"]


@st.composite
def mutated(draw, text: str):
    """text with 1-4 edits: delete a span, insert a token, or replace a span by a token."""
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 12)))
        op = draw(st.sampled_from(["delete", "insert", "replace"]))
        tok = draw(st.sampled_from(TOKENS)) if op != "delete" else ""
        text = text[:i] + tok + (text[i:] if op == "insert" else text[j:])
    return text


def only_value_errors(fn, *args, **kw):
    try:
        return fn(*args, **kw)
    except ValueError as exc:
        msg = str(exc)
        assert msg.strip(), "ValueError without a message"
        assert "\n" not in msg.strip(), f"message is not one line: {msg!r}"
        return None


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    box_glb(d / "box.glb")
    (d / "a.png").write_bytes(png_bytes(4, 4, 8, 6))
    (d / "labels.png").write_bytes(png_bytes(4, 4, 8, 0, np.ones((4, 4, 1))))
    return d


@FUZZ
@given(text=mutated(ROSTER))
def test_load_roster_on_mutated_text(fuzz_dir, text):
    p = fuzz_dir / "roster.toml"
    p.write_text(text, encoding="utf-8")
    only_value_errors(load_roster, p)
    only_value_errors(load_roster, p, check_meshes=False)


@FUZZ
@given(text=mutated(SCENE))
def test_load_scene_on_mutated_text(fuzz_dir, text):
    p = fuzz_dir / "s.toml"
    p.write_text(text, encoding="utf-8")
    only_value_errors(load_scene, p)


MANIFEST = """\
name = "shots"
[classes.scout]
labels = "labels.png"
label_names = ["body"]
roles = { chest = ["body"] }
[[images]]
class = "scout"
team = "red"
view = "front"
image = "a.png"
"""


@FUZZ
@given(text=mutated(MANIFEST))
def test_load_image_manifest_on_mutated_text(fuzz_dir, text):
    p = fuzz_dir / "manifest.toml"
    p.write_text(text, encoding="utf-8")
    result = only_value_errors(load_image_manifest, p)
    if result is not None:
        for entry in result[1]:
            only_value_errors(entry.frame)


GOOD_PNG = png_bytes(6, 5, 8, 6, np.arange(6 * 5 * 4).reshape(5, 6, 4) % 256)


@FUZZ
@given(data=st.one_of(st.binary(max_size=300), st.binary(max_size=200).map(lambda b: b"\x89PNG\r\n\x1a\n" + b),
                      st.integers(0, len(GOOD_PNG)).map(lambda n: GOOD_PNG[:n]),
                      st.tuples(st.integers(8, len(GOOD_PNG) - 1), st.integers(0, 255)).map(
                          lambda t: GOOD_PNG[:t[0]] + bytes([t[1]]) + GOOD_PNG[t[0] + 1:])),
       colour=st.booleans())
def test_read_image_on_random_and_damaged_bytes(fuzz_dir, data, colour):
    p = fuzz_dir / "t.png"
    p.write_bytes(data)
    arr = only_value_errors(read_image, p, "fuzz", colour=colour)
    if arr is not None:        # a damaged byte that still decodes: a proper image in [0, 1]
        assert arr.ndim == 3 and arr.shape[2] in (1, 2, 3, 4) and arr.dtype == np.float32
        assert np.isfinite(arr).all() and arr.min() >= 0 and arr.max() <= 1


GOOD_MESHES = {
    "glb": trimesh.creation.box().export(file_type="glb"),
    "obj": trimesh.creation.box().export(file_type="obj").encode(),
    "ply": trimesh.creation.box().export(file_type="ply"),
}


@FUZZ
@given(ext=st.sampled_from(sorted(GOOD_MESHES)),
       how=st.sampled_from(["random", "truncated", "flipped"]), seed=st.integers(0, 2 ** 32 - 1),
       cut=st.floats(0.0, 1.0))
def test_load_geometry_on_random_and_damaged_bytes(fuzz_dir, ext, how, seed, cut):
    good = GOOD_MESHES[ext]
    rng = np.random.default_rng(seed)
    if how == "random":
        data = rng.integers(0, 256, int(cut * 400), dtype=np.uint8).tobytes()
    elif how == "truncated":
        data = good[:int(cut * len(good))]
    else:
        b = bytearray(good)
        for i in rng.integers(0, len(b), 3):
            b[i] = int(rng.integers(0, 256))
        data = bytes(b)
    p = fuzz_dir / f"m.{ext}"
    p.write_bytes(data)
    g = only_value_errors(load_geometry, p)
    if g is not None:          # what loads is a usable mesh: finite, faces in range
        assert len(g.faces) > 0 and np.isfinite(g.vertices).all()
        assert g.faces.min() >= 0 and g.faces.max() < len(g.vertices)


# ------------------------------------------------------------------------------ type confusion

scalars = st.one_of(st.integers(-10 ** 6, 10 ** 6), st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
                    st.text(max_size=8), st.sampled_from(["#FF0000", "box.glb", "a.png", "front", "tf2", "+Z", ""]))
values = st.recursive(scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.text("abcxyz_", min_size=1, max_size=5),
                                                                       inner, max_size=3)), max_leaves=6)


def _paths(doc, prefix=()):
    """Every key path into nested dicts and lists."""
    if isinstance(doc, dict):
        items = doc.items()
    elif isinstance(doc, list):
        items = enumerate(doc)
    else:
        return
    for k, v in items:
        yield prefix + (k,)
        yield from _paths(v, prefix + (k,))


@st.composite
def retyped(draw, text: str):
    """The document with 1-3 values (anywhere in the tree) replaced by random TOML values."""
    import tomllib

    doc = tomllib.loads(text)
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(doc))
        path = draw(st.sampled_from(paths))
        node = doc
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = draw(values)
    return doc


def _written(path, doc):
    """path holding doc as TOML; None when TOML cannot write doc's shape (e.g. a list mixing tables
    and scalars), and there is nothing to load."""
    import tomli_w

    try:
        text = tomli_w.dumps(doc)
    except (TypeError, ValueError):
        return None
    path.write_text(text, encoding="utf-8")
    return path


@FUZZ
@given(doc=retyped(ROSTER))
def test_load_roster_on_retyped_values(fuzz_dir, doc):
    p = _written(fuzz_dir / "roster.toml", doc)
    roster = None if p is None else only_value_errors(load_roster, p, check_meshes=False)
    if roster is not None:     # and what loads can make its first scene (or says why not)
        c, t = roster.class_names[0], roster.team_names[0]
        only_value_errors(roster.scene, c, t, roster.views[0])


@FUZZ
@given(doc=retyped(SCENE))
def test_load_scene_on_retyped_values(fuzz_dir, doc):
    p = _written(fuzz_dir / "s.toml", doc)
    if p is not None:
        only_value_errors(load_scene, p)


@FUZZ
@given(doc=retyped(MANIFEST))
def test_load_image_manifest_on_retyped_values(fuzz_dir, doc):
    p = _written(fuzz_dir / "manifest.toml", doc)
    if p is not None:
        only_value_errors(load_image_manifest, p)


# ------------------------------------------------------------------------------ model params

PARAM_KEYS = {"gooch": ["b", "y", "alpha", "beta"],
              "lake": ["levels", "boundaries", "specular_start", "specular_amount", "size"],
              "xtoon": ["detail", "z_min", "r", "s", "texture", "shadow", "background"]}
PARAM_VALUES = [0, 1, -1, 0.5, 2, 3, 1e9, -1e9, float("nan"), float("inf"), True, "depth", "orientation", "highlight",
                "x", [], [0.5], [0.2, 0.8], [0.9, 0.1], [1, 2, 3], [-1, 0, 0], [[0.1, 0.2, 0.3]], [[[0.1, 0.2, 0.3]]],
                [[[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]]], {}, {"a": 1}]


@FUZZ
@given(model=st.sampled_from(sorted(PARAM_KEYS)), data=st.data())
def test_model_params_load_with_a_named_error_or_render_sane(model, data):
    """Any params table for gooch, lake, xtoon: a one-line ValueError naming the file and material
    at load time, or a material that renders finite and non-negative (nothing fails at render)."""
    from pathlib import Path

    from reference_shading.camera import orbit_camera
    from reference_shading.plan import Needs
    from reference_shading.render import render
    from reference_shading.scene import AmbientCube, Light, Scene
    from reference_shading.scene_io import material_from_dict

    keys = data.draw(st.lists(st.sampled_from(PARAM_KEYS[model]), min_size=1, max_size=3, unique=True))
    params = {k: data.draw(st.sampled_from(PARAM_VALUES)) for k in keys}
    try:
        m = material_from_dict({"model": model, "params": params}, "f.toml: materials.m", Path("."), "m")
    except ValueError as exc:
        assert str(exc).startswith("f.toml: materials.m: ") and "\n" not in str(exc)
        return
    g = SPHERE_SMALL
    cam = orbit_camera(g.bounds, projection="orthographic", height_px=8)
    r = render(Scene(geometry=g, materials=[m], lights=[Light(direction=(0.3, 0.5, 0.81))],
                     ambient=AmbientCube.uniform((0.05, 0.05, 0.05)), camera=cam), Needs(shading=True))
    assert np.isfinite(r.linear).all() and (r.linear >= 0).all()


SPHERE_SMALL = __import__("reference_shading.primitives", fromlist=["x"]).primitive_geometry("sphere", subdivisions=1)


MATERIAL_KEYS = ["specular_mask", "exponent", "rim_mask", "rim_mask_amount", "phong_boost", "rim_boost", "rim_exponent",
                 "fresnel_ranges", "half_lambert", "phong_tint", "albedo", "warp", "variant", "phong", "rim"]
MATERIAL_VALUES = [0, 1, -1, 0.5, 1e-300, 1e300, 150, 1e6, [0, 0, 0], [1, 1, 1], [-1, 0, 2], [1e300, 1, 1],
                   [0.5, -1, 3], [1, -2, 0.5], [2, 0, -1], [0, 0, 100], "engine", "paper", True, False,
                   [[0, "#000000"]], [[0, [1e300, 0, 0]]], [[0.5, "#FF0000"], [0.5, "#00FF00"]], "#FFFFFF",
                   [1e308, 1e308, 1e308]]


@FUZZ
@given(model=st.sampled_from(model_names()), data=st.data())
def test_material_keys_load_with_a_named_error_or_render_sane(model, data):
    """Any values for the numeric Material keys: a named ValueError at load time, or a material that
    renders finite and non-negative (no overflow to inf, no exponent that underflows to 0)."""
    import warnings
    from pathlib import Path

    from reference_shading.camera import orbit_camera
    from reference_shading.plan import Needs
    from reference_shading.render import render
    from reference_shading.scene import AmbientCube, Light, Scene
    from reference_shading.scene_io import material_from_dict

    keys = data.draw(st.lists(st.sampled_from(MATERIAL_KEYS), min_size=1, max_size=4, unique=True))
    doc = {"model": model, **{k: data.draw(st.sampled_from(MATERIAL_VALUES)) for k in keys}}
    try:
        m = material_from_dict(doc, "f.toml: materials.m", Path("."), "m")
    except ValueError as exc:
        assert str(exc).startswith("f.toml: materials.m") and "\n" not in str(exc)
        return
    cam = orbit_camera(SPHERE_SMALL.bounds, projection="orthographic", height_px=8)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)          # overflow in a cast is a failure here
        r = render(Scene(geometry=SPHERE_SMALL, materials=[m], lights=[Light(direction=(0.3, 0.5, 0.81))],
                         ambient=AmbientCube.uniform((0.05, 0.05, 0.05)), camera=cam), Needs(shading=True))
    assert np.isfinite(r.linear).all() and (r.linear >= 0).all()
