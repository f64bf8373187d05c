"""Broken inputs say what is wrong in words, and one broken class never stops the others
(ARCHITECTURE.md, "Inputs are untrusted"): unreadable textures, damaged meshes, bad sidecars.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hard_helpers import ROSTER, assert_one_error_line, box_glb, png_bytes, run_cli
from readkit.inputs.roster import UnreadableMaterial, load_roster
from reference_shading.textures import UnreadableImage, read_image


# ------------------------------------------------------------------------------ texture files

def _random_png(width=32, height=32) -> bytes:
    rows = np.random.default_rng(0).integers(0, 256, (height, width, 3))
    return png_bytes(width, height, 8, 2, rows)


@pytest.mark.parametrize("data, message", [
    (None, "w: file not found: {p}"),
    (b"hello\n", "w: {p}: cannot read image: not an image file (or not a format Pillow reads)"),
    (b"", "w: {p}: cannot read image: not an image file (or not a format Pillow reads)"),
    (_random_png()[:200], "w: {p}: cannot read image: truncated or corrupt (image file is truncated)"),
], ids=["missing", "text", "empty", "truncated png"])
def test_read_image_says_what_is_wrong(tmp_path, data, message):
    p = tmp_path / "t.png"
    if data is not None:
        p.write_bytes(data)
    with pytest.raises(UnreadableImage) as info:
        read_image(p, "w")
    assert str(info.value) == message.format(p=p)


def test_read_image_without_where_leads_with_the_path(tmp_path):
    with pytest.raises(UnreadableImage, match=r"^/.*nope\.png: file not found$"):
        read_image(tmp_path / "nope.png")
    (tmp_path / "d.png").mkdir()
    with pytest.raises(UnreadableImage, match=r"^w: not a file: /.*d\.png$"):
        read_image(tmp_path / "d.png", "w")


# ------------------------------------------------------------------------------ a material's texture in a roster

# Two classes on one mesh: "box" uses only cloth and boots, "skinned" wears skin on its chest.
TWO_CLASSES = ROSTER + """\
[materials.skin]
albedo = "#E0AC8A"
[classes.skinned]
mesh = "box.glb"
labels = "node"
material = "cloth"
parts = { chest = "skin" }
"""


def _roster_with(tmp_path, text: str) -> Path:
    box_glb(tmp_path / "box.glb")
    path = tmp_path / "roster.toml"
    path.write_text(text, encoding="utf-8")
    return path


RED_CLOTH = 'cloth = { albedo = "#B8383B" }'        # the line of [teams.red.materials]


def _skin_texture(key: str, line: str) -> str:
    """TWO_CLASSES with `line` (naming textures/skin.png) in the table `key` names."""
    if key == "materials.skin":
        return TWO_CLASSES.replace("[materials.skin]\n", f"[materials.skin]\n{line}\n")
    if key == "teams.red.materials.skin":
        return TWO_CLASSES.replace(RED_CLOTH, f"{RED_CLOTH}\nskin = {{ {line} }}")
    return TWO_CLASSES + f"override = {{ {line} }}\n"          # classes.skinned.override


def _audit(capsys, tmp_path, path):
    """(exit code, stderr, {(subject, team, status): reason}) of a value_gradient audit; a finding
    that is not an error carries a measured value."""
    code, out, err = run_cli(capsys, "audit", path, "--out", tmp_path / "out", "--only", "value_gradient")
    checks = json.loads((tmp_path / "out" / "report.json").read_text())["checks"]
    assert all(isinstance(c["value"], float) for c in checks if c["status"] != "error")
    return code, err, {(c["subject"], c["team"], c["status"]): c.get("reason") or None for c in checks}


UNREADABLE = [("missing", None, "file not found: textures/skin.png"),
              ("not an image", b"just some text\n",
               "textures/skin.png: cannot read image: not an image file (or not a format Pillow reads)")]


@pytest.mark.parametrize("what, data, why", UNREADABLE, ids=[u[0] for u in UNREADABLE])
@pytest.mark.parametrize("key, line", [("materials.skin", 'albedo_texture = "textures/skin.png"'),
                                       ("materials.skin", 'warp = "textures/skin.png"'),
                                       ("teams.red.materials.skin", 'exponent_texture = "textures/skin.png"'),
                                       ("classes.skinned.override", 'albedo_texture = "textures/skin.png"')])
def test_unreadable_texture_is_an_error_of_the_classes_using_it(tmp_path, capsys, what, data, why, key, line):
    """Exit 2, report.json written: error findings for the class that uses the material, reason
    naming the roster file and the key (path relative to the roster); real findings for the other."""
    path = _roster_with(tmp_path, _skin_texture(key, line))
    if data is not None:
        (tmp_path / "textures").mkdir()
        (tmp_path / "textures" / "skin.png").write_bytes(data)
    code, err, checks = _audit(capsys, tmp_path, path)
    reason = f"roster.toml: {key}.{line.split(' =')[0]}: {why}"
    assert code == 2
    assert checks == {("box", "red", "pass"): None, ("box", "blu", "pass"): None, ("skinned", None, "error"): reason}
    assert_one_error_line(err, reason)


def test_team_overriding_only_a_colour_is_told_the_library_texture_key(tmp_path, capsys):
    text = _skin_texture("materials.skin", 'albedo_texture = "textures/skin.png"').replace(
        RED_CLOTH, f'{RED_CLOTH}\nskin = {{ albedo = "#FFFFFF" }}')
    code, err, checks = _audit(capsys, tmp_path, _roster_with(tmp_path, text))
    assert checks[("skinned", None, "error")] == ("roster.toml: materials.skin.albedo_texture: "
                                                  "file not found: textures/skin.png")


def test_unused_unreadable_texture_leaves_the_audit_alone(tmp_path, capsys):
    """A library material no class wears: every class audits, exit 0 (no error)."""
    text = TWO_CLASSES + '[materials.unused]\nalbedo_texture = "gone.png"\n'
    code, err, checks = _audit(capsys, tmp_path, _roster_with(tmp_path, text))
    assert code == 0, err
    assert {status for _, _, status in checks} == {"pass"}


def test_load_roster_raises_for_an_unreadable_texture_unless_told_to_defer(tmp_path):
    """The library default (check_meshes=True) refuses the roster at once; check_meshes=False (the
    audit's) defers the error to the classes that use the material."""
    path = _roster_with(tmp_path, _skin_texture("materials.skin", 'albedo_texture = "textures/skin.png"'))
    with pytest.raises(ValueError, match=r"roster.toml: materials.skin.albedo_texture: file not found: .*skin.png$"):
        load_roster(path)
    roster = load_roster(path, check_meshes=False)
    assert isinstance(roster.teams["red"].materials["skin"], UnreadableMaterial)
    assert len(roster.materials_for("box", "red")[1]) == 2
    with pytest.raises(ValueError, match=r"roster.toml: materials.skin.albedo_texture: file not found"):
        roster.scene("skinned", "blu")


def test_a_texture_file_is_read_once_per_roster(tmp_path):
    """Every team and class override naming the same texture shares one image."""
    path = _roster_with(tmp_path, _skin_texture("classes.skinned.override", "exponent = 3.0").replace(
        '[materials.skin]\n', '[materials.skin]\nalbedo_texture = "skin.png"\n'))
    (tmp_path / "skin.png").write_bytes(_random_png(4, 4))
    roster = load_roster(path)
    skins = [roster.teams[t].materials["skin"] for t in ("red", "blu")]
    skins += [roster.classes["skinned"].materials[t]["skin"] for t in ("red", "blu")]
    assert all(m.albedo_texture is skins[0].albedo_texture for m in skins)
