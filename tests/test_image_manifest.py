"""Image manifests: the committed screenshots example, known-answer frames, and clear errors."""
from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from PIL import Image

from assets import SCREENSHOTS, srgb_decode
from readkit.inputs.image_manifest import load_image_manifest

SHOTS = SCREENSHOTS.parent
CLASSES = ["scout", "soldier", "pyro", "demoman", "heavy", "engineer", "medic", "sniper", "spy"]


def test_committed_screenshots_manifest():
    name, entries = load_image_manifest(SHOTS / "manifest.toml")
    assert name == "tf2_screenshots"
    assert [(e.class_name, e.team) for e in entries] == [(c, t) for c in CLASSES for t in ("red", "blu")]
    assert {e.view for e in entries} == {"front"}
    for e in entries:
        assert e.image.stat().st_size < 30_000 and e.labels.stat().st_size < 30_000
        assert e.labels.name == f"{e.class_name}_labels.png"
        assert {"feet", "chest", "weapon"} <= set(e.label_names)
        with Image.open(e.image) as im:
            assert im.mode == "RGBA" and im.size[1] == 128
        with Image.open(e.labels) as im:
            assert im.mode == "P"
    medic = next(e for e in entries if e.class_name == "medic")
    assert medic.roles["legs"] == ["legs", "coat"]


@pytest.mark.parametrize("cls", ["heavy", "spy"])
def test_screenshot_frames_line_up_with_labels(cls):
    _, entries = load_image_manifest(SHOTS / "manifest.toml")
    f = next(e for e in entries if e.class_name == cls and e.team == "red").frame()
    assert f.source == "image" and f.rgb.shape[:2] == f.alpha.shape == f.labels.shape
    assert np.all(f.alpha[f.labels >= 0] > 0)            # a label only where the figure is
    assert np.all(f.labels[f.alpha >= 1.0] >= 0)          # fully covered pixels all carry a label
    rows = np.arange(f.alpha.shape[0])[:, None] * np.ones_like(f.alpha)
    feet, chest = f.role_mask("feet"), f.role_mask("chest")
    assert feet.sum() > 20 and chest.sum() > 100
    assert rows[feet].mean() > rows[chest].mean()         # feet below the chest (row 0 is the top)


def _manifest(tmp_path, text, rgba=None, labels=None):
    rgba = np.array([[[255, 0, 0, 255], [0, 0, 0, 0]], [[0, 128, 255, 128], [188, 188, 188, 255]]], np.uint8) \
        if rgba is None else rgba
    Image.fromarray(rgba, "RGBA").save(tmp_path / "a.png")
    lab = np.array([[1, 0], [2, 1]], np.uint8) if labels is None else labels
    Image.fromarray(lab, "L").save(tmp_path / "a_labels.png")
    p = tmp_path / "manifest.toml"
    p.write_text(text)
    return p


GOOD = """\
name = "tiny"
[classes.box]
labels = "a_labels.png"
label_names = ["chest", "feet"]
[[images]]
class = "box"
team = "red"
image = "a.png"
"""


def test_known_answer_frame(tmp_path):
    name, entries = load_image_manifest(_manifest(tmp_path, GOOD))
    assert name == "tiny" and len(entries) == 1
    e = entries[0]
    assert e.key == ("box", "red", "front") and e.roles == {"chest": ["chest"], "feet": ["feet"]}
    f = e.frame()
    expect = srgb_decode(np.array([[[255, 0, 0], [0, 0, 0]], [[0, 128, 255], [188, 188, 188]]]) / 255.0)
    assert f.rgb == pytest.approx(expect, abs=1e-6)
    assert f.alpha == pytest.approx(np.array([[1.0, 0.0], [128 / 255, 1.0]]), abs=1e-6)
    assert f.labels.tolist() == [[0, -1], [1, 0]]
    assert f.role_mask("chest").tolist() == [[True, False], [False, True]]


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace('name = "tiny"', 'name = "tiny'), r"manifest.toml: invalid TOML .*line 1"),
    (lambda t: "size = 3\n" + t, r"manifest.toml: size: unknown key"),
    (lambda t: t.replace('image = "a.png"', 'image = "a.png"\nalpha = 1'), r"images\[0\].alpha: unknown key"),
    (lambda t: t.replace('image = "a.png"', 'image = "b.png"'), r"images\[0\].image: file not found: .*b.png"),
    (lambda t: t.replace('team = "red"\n', ""), r"images\[0\].team: missing"),
    (lambda t: t.replace('team = "red"', "team = 1"), r"images\[0\].team: expected a non-empty string, found 1"),
    (lambda t: t.replace('image = "a.png"', 'image = "a.png"\nview = "top"'), r"images\[0\].view: expected one of"),
    (lambda t: t.replace('labels = "a_labels.png"', 'labels = "nolabels.png"'),
     r"classes.box.labels: file not found"),
    (lambda t: t.replace('label_names = ["chest", "feet"]\n', ""), r"classes.box.label_names: missing"),
    (lambda t: t.replace('label_names = ["chest", "feet"]', 'label_names = ["chest"]'),
     r"images\[0\].labels: a_labels.png: label map holds index 2, but only 1 label_names"),
    (lambda t: t + t[t.index("[[images]]"):], r"images\[1\]: a second image for class 'box'"),
    (lambda t: "images = 3\n" + t[:t.index("[[images]]")], r"manifest.toml: images: expected one or more"),
])
def test_bad_manifest_names_file_and_key(tmp_path, edit, message):
    path = _manifest(tmp_path, edit(GOOD))
    with pytest.raises(ValueError, match=message) as info:
        load_image_manifest(path)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


def test_label_map_size_and_mode_errors(tmp_path):
    path = _manifest(tmp_path, GOOD, labels=np.zeros((3, 2), np.uint8))
    with pytest.raises(ValueError, match=r"images\[0\].labels: label map a_labels.png is 2x3, image a.png is 2x2"):
        load_image_manifest(path)
    path = _manifest(tmp_path, GOOD)
    Image.fromarray(np.zeros((2, 2, 3), np.uint8), "RGB").save(tmp_path / "a_labels.png")
    with pytest.raises(ValueError, match=r"label map must be an 8-bit grey or palette PNG, found mode RGB"):
        load_image_manifest(path)


def test_make_screenshots_is_deterministic(tmp_path):
    spec = importlib.util.spec_from_file_location("make_screenshots", SHOTS / "make_screenshots.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    pa = mod.make(tmp_path / "a", height=40, spp=1)
    pb = mod.make(tmp_path / "b", height=40, spp=1)
    files = sorted(x.name for x in (tmp_path / "a").iterdir())
    assert len(files) == 9 * 3 + 1
    assert all((tmp_path / "a" / n).read_bytes() == (tmp_path / "b" / n).read_bytes() for n in files)
    name, entries = load_image_manifest(pa)
    assert name == "tf2_screenshots" and len(entries) == 18 and pb.is_file()
