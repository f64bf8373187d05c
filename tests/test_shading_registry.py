"""The shading-model registry (reference_shading/shading/__init__.py) is the one list of models: a
model defined outside the package and registered there is accepted by scene files and rendered,
with no edit to scene.py, scene_io.py or the renderer."""
import importlib.util

import numpy as np
import pytest

from reference_shading import shading
from reference_shading.plan import Needs
from reference_shading.render import render
from reference_shading.scene_io import load_scene

FLAT = '''"""Flat: I = k_d, whatever the lights (the smallest model the contract allows)."""
import numpy as np

NAME = "flat"
TERMS = ("albedo",)


def validate_material(m):
    pass


def terms_needed(material, lights):
    return frozenset(TERMS)


def shade(surface, lights, ambient, up, material, terms):
    return np.array(surface.k_d, np.float32)
'''

SCENE = '''name = "flat"
[mesh]
primitive = "sphere"
subdivisions = 2
material = "m"
[materials.m]
model = "flat"
albedo = [0.2, 0.4, 0.6]
[[lights]]
direction = [0.0, 0.6, 0.8]
[camera]
height = 16
'''


def module_from(path):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def registry(monkeypatch):
    """The registry as it is, restored after the test (whatever the test registers ends with it)."""
    monkeypatch.setattr(shading, "MODELS", dict(shading.MODELS))
    return shading


def test_a_new_model_is_one_module_and_one_registration(tmp_path, registry):
    (tmp_path / "flat.py").write_text(FLAT)
    (tmp_path / "flat.toml").write_text(SCENE)
    with pytest.raises(ValueError, match=r"materials\.m\.model: expected one of lambert, .*found 'flat'"):
        load_scene(tmp_path / "flat.toml")
    registry.register(module_from(tmp_path / "flat.py"))
    assert registry.model_names()[-1] == "flat"
    scene, _ = load_scene(tmp_path / "flat.toml")
    r = render(scene, Needs(aovs=frozenset({"albedo"})))
    assert r.plan.terms == {"m": ["albedo"]}
    assert r.coverage.max() == 1.0
    np.testing.assert_array_equal(r.linear, r.aovs["albedo"])           # I = k_d wherever a sample hit


def test_a_model_module_is_checked_when_registered(tmp_path, registry):
    (tmp_path / "lambert_again.py").write_text(FLAT.replace('NAME = "flat"', 'NAME = "lambert"'))
    with pytest.raises(ValueError, match="'lambert': already registered by reference_shading.shading.lambert"):
        registry.register(module_from(tmp_path / "lambert_again.py"))
    (tmp_path / "no_shade.py").write_text(FLAT.replace("def shade(", "def shade_it("))
    with pytest.raises(TypeError, match="'no_shade': missing shade"):
        registry.register(module_from(tmp_path / "no_shade.py"))
    assert registry.model_names() == ("lambert", "half_lambert", "gooch", "lake", "xtoon", "tf2")
    registry.register(registry.get_model("tf2"))                         # the same module again: no change
    assert registry.model_names() == ("lambert", "half_lambert", "gooch", "lake", "xtoon", "tf2")
