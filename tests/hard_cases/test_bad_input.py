"""Bad input at every entry point: scene file, roster file, meshes, textures,
images, CLI arguments. Each is one stderr line "readkit: error: ..." naming the file and the key or
element, exit code 2, no traceback; with --debug the exception (and so its traceback) comes out.

Unreadable files: the tests run as root, where chmod 000 does not stop reading, so "unreadable" is
tested with a directory where a file is expected (and chmod 000 only when not root).
"""
from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image

from assets import ROSTER, SCENE, assert_one_error_line, nonempty, png_bytes, run_cli, srgb_decode, write_roster
from readkit.cli import main
from reference_shading import textures
from reference_shading.textures import read_image


# ------------------------------------------------------------------------------ scene files

def _scene(tmp_path, text, name="s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _edit(old, new):
    def f(t):
        assert old in t
        return t.replace(old, new, 1)
    return f


SCENE_CASES = [
    ("invalid toml", _edit("[mesh]", "[mesh"), ["s.toml", "invalid TOML", "line 2"]),
    ("unknown top key", lambda t: "colour_sapce = 1\n" + t, ["s.toml: colour_sapce: unknown key"]),
    ("unknown camera key", _edit("spp = 1", "spp = 1\nfast = true"), ["s.toml: camera.fast: unknown key"]),
    ("spp wrong type", _edit("spp = 1", 'spp = "1"'), ["camera.spp: expected an integer, found '1'"]),
    ("spp 0", _edit("spp = 1", "spp = 0"), ["camera.spp: expected a value >= 1, found 0"]),
    ("zero-size image", _edit("height = 16", "height = 0"), ["camera.height: expected a value >= 1, found 0"]),
    ("zero width", _edit("height = 16", "height = 16\nwidth = 0"), ["camera.width: expected a value >= 1"]),
    ("negative exponent", _edit('albedo = "#808080"', 'albedo = "#808080"\nexponent = -2'),
     ["materials.m.exponent: expected a value > 0.0, found -2"]),
    ("zero exponent", _edit('albedo = "#808080"', 'albedo = "#808080"\nexponent = 0'),
     ["materials.m.exponent: expected a value > 0.0, found 0"]),
    ("nan exponent", _edit('albedo = "#808080"', 'albedo = "#808080"\nexponent = nan'),
     ["materials.m.exponent: expected a finite number"]),
    ("bad colour", _edit('"#808080"', '"#80808"'), ["materials.m.albedo: expected a colour"]),
    ("negative colour", _edit('"#808080"', "[0.5, -0.1, 0.2]"), ["materials.m.albedo: colour components must be >= 0"]),
    ("infinite colour", _edit('"#808080"', "[0.5, inf, 0.2]"), ["materials.m.albedo: expected finite numbers"]),
    ("unknown model", _edit('model = "tf2"', 'model = "pbr"'), ["materials.m.model: expected one of"]),
    ("light zero direction", _edit("[0.3, 0.5, 0.8]", "[0, 0, 0]"), ["lights[0].direction: direction must not be zero"]),
    ("light wrong type", _edit("[0.3, 0.5, 0.8]", '"up"'), ["lights[0].direction: expected a list of 3 numbers"]),
    ("light name not a string", _edit("direction = [0.3, 0.5, 0.8]", "direction = [0.3, 0.5, 0.8]\nname = 3"),
     ["lights[0].name: expected a string, found 3"]),
    ("lights not tables", lambda t: "lights = 3\n" + t.replace("[[lights]]\ndirection = [0.3, 0.5, 0.8]\n", ""),
     ["s.toml: lights: expected [[lights]] tables"]),
    ("camera at its target", _edit("spp = 1", "spp = 1\nposition = [1, 2, 3]\ntarget = [1, 2, 3]"),
     ["s.toml: camera.target: expected a point other than the position"]),
    ("camera far away", _edit("spp = 1", "spp = 1\nposition = [1e300, 0, 0]"),
     ["s.toml: camera.position: expected coordinates within +-1e+12"]),
    ("camera a hair from its target", _edit("spp = 1", "spp = 1\nposition = [0, 0, 1e-300]"),
     ["s.toml: camera: target - position must be a finite non-zero vector"]),
    ("point light far away", _edit("direction = [0.3, 0.5, 0.8]", 'kind = "point"\nposition = [0, -1e200, 0]'),
     ["s.toml: lights[0].position: expected coordinates within +-1e+12"]),
    ("warp stop out of range", _edit('albedo = "#808080"', 'albedo = "#808080"\nwarp = [[1.5, "#000000"]]'),
     ["materials.m.warp[0]: expected a value <= 1.0, found 1.5"]),
    ("unknown part", _edit('material = "m"', 'material = "m"\nparts = { chest = "m" }'),
     ["s.toml: mesh.parts.chest: no such part in the mesh"]),
    ("unknown material", _edit('material = "m"', 'material = "skin"'), ["s.toml: mesh.material: no material 'skin'"]),
    ("no mesh", lambda t: t.replace('[mesh]\nprimitive = "sphere"\nsubdivisions = 2\nmaterial = "m"\n', ""),
     ["s.toml: mesh: missing table [mesh]"]),
    ("name not a string", _edit('name = "s"', "name = 7"), ["s.toml: name: expected a non-empty string, found 7"]),
    ("gooch param wrong type", _edit('model = "tf2"', 'model = "gooch"\nparams = { b = "blue" }'),
     ["s.toml: materials.m: params.b: expected a number, got 'blue'"]),
    ("xtoon detail unknown", _edit('model = "tf2"', 'model = "xtoon"\nparams = { detail = "fog" }'),
     ["s.toml: materials.m: params.detail", "expected one of"]),
    ("lake levels wrong", _edit('model = "tf2"', 'model = "lake"\nparams = { levels = [-1] }'),
     ["s.toml: materials.m: params.levels"]),
    ("gooch param infinite", _edit('model = "tf2"', 'model = "gooch"\nparams = { alpha = inf }'),
     ["s.toml: materials.m: params.alpha: expected a finite number >= 0"]),
    ("lake size infinite", _edit('model = "tf2"', 'model = "lake"\nparams = { size = inf }'),
     ["s.toml: materials.m: params.size: expected a whole number of texels"]),
    ("lake size huge", _edit('model = "tf2"', 'model = "lake"\nparams = { size = 1e12 }'),
     ["s.toml: materials.m: params.size: expected a whole number of texels in [2, 65536]"]),
    ("xtoon negative shadow", _edit('model = "tf2"', 'model = "xtoon"\nparams = { shadow = [-1, 0, 0] }'),
     ["s.toml: materials.m: params.shadow: expected an (r,g,b) colour of three finite numbers >= 0"]),
    ("xtoon background table", _edit('model = "tf2"', 'model = "xtoon"\nparams = { background = {} }'),
     ["s.toml: materials.m: params.background: expected an (r,g,b) colour"]),
    ("xtoon texture strings", _edit('model = "tf2"', 'model = "xtoon"\nparams = { texture = [["a"]] }'),
     ["s.toml: materials.m: params.texture: expected an (H,W,3) array of numbers"]),
    ("colour too large", _edit('"#808080"', "[1e300, 1, 1]"), ["materials.m.albedo: colour components must be <= 10000"]),
    ("exponent underflows", _edit('albedo = "#808080"', 'albedo = "#808080"\nexponent = 1e-300'),
     ["materials.m.exponent: expected an exponent in [1e-06, 10000]"]),
    ("intensity too large", _edit("direction = [0.3, 0.5, 0.8]", "direction = [0.3, 0.5, 0.8]\nintensity = 1e300"),
     ["lights[0].intensity: expected a value <= 1000000.0"]),
    ("fresnel ranges huge", _edit('albedo = "#808080"', 'albedo = "#808080"\nfresnel_ranges = [0, 1, 1e308]'),
     ["materials.m.fresnel_ranges: expected three numbers within +-10000"]),
    ("aov unknown", lambda t: t + '[output]\naovs = ["normals"]\n', ["s.toml: output.aovs[0]: expected one of"]),
]


@pytest.mark.parametrize("edit, needles", [c[1:] for c in SCENE_CASES], ids=[c[0] for c in SCENE_CASES])
def test_bad_scene_file_is_one_line_naming_file_and_key(tmp_path, capsys, edit, needles):
    path = _scene(tmp_path, edit(SCENE))
    code, out, err = run_cli(capsys, "render", path, "--out", tmp_path / "out")
    assert code == 2
    assert_one_error_line(err, *needles)
    assert not (tmp_path / "out").exists()


def test_good_scene_renders(tmp_path, capsys):
    """Control for the cases above: the unedited scene renders (exit 0, PNG written)."""
    code, out, err = run_cli(capsys, "render", _scene(tmp_path, SCENE), "--out", tmp_path / "out")
    assert code == 0, err
    assert (tmp_path / "out" / "s.png").is_file()


def test_scene_name_cannot_write_outside_out(tmp_path, capsys):
    """The scene name is a file stem: a name with path separators and dots stays inside --out."""
    path = _scene(tmp_path, SCENE.replace('name = "s"', 'name = "../../escape"'))
    code, out, err = run_cli(capsys, "render", path, "--out", tmp_path / "a" / "b")
    assert code == 0, err
    assert not list(tmp_path.glob("escape*")) and not list((tmp_path / "a").glob("escape*"))
    assert (tmp_path / "a" / "b" / "_.._escape.png").is_file()


def test_huge_light_direction_is_normalised_without_overflow(tmp_path, capsys):
    from reference_shading.scene_io import load_scene

    scene, _ = load_scene(_scene(tmp_path, SCENE.replace("[0.3, 0.5, 0.8]", "[1e308, 1e308, 0]")))
    assert scene.lights[0].direction == pytest.approx((2 ** -0.5, 2 ** -0.5, 0.0))


# ------------------------------------------------------------------------------ meshes

def _obj(tmp_path, text, name="m.obj") -> Path:
    p = tmp_path / name
    p.write_bytes(text if isinstance(text, bytes) else text.encode())
    return p


GLB = None


def _glb_bytes():
    global GLB
    if GLB is None:
        GLB = trimesh.creation.box().export(file_type="glb")
    return GLB


MESH_CASES = [
    ("truncated glb", "m.glb", lambda: _glb_bytes()[:len(_glb_bytes()) // 2], "truncated GLB"),
    ("glb header only", "m.glb", lambda: _glb_bytes()[:12], "truncated GLB (12 of the"),
    ("garbage glb", "m.glb", lambda: bytes(range(256)) * 4, "not a GLB file"),
    ("empty glb", "m.glb", lambda: b"", "m.glb: empty file"),
    ("garbage obj", "m.obj", lambda: b"\x00\xff\x10garbage\n", "not UTF-8 text (byte 1)"),
    ("obj without faces", "m.obj", lambda: b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no triangles"),
    ("empty obj", "m.obj", lambda: b"", "m.obj: empty file"),
    ("nan vertex", "m.obj", lambda: b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "not all finite"),
    ("infinite vertex", "m.obj", lambda: b"v inf 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "not all finite"),
    ("face index out of range", "m.obj", lambda: b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n",
     "face 1 (line 4) refers to vertex 9 of 3"),
    ("garbage ply", "m.ply", lambda: b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n",
     "truncated PLY (1 of the 3 lines"),
]


@pytest.mark.parametrize("name, data, why", [c[1:] for c in MESH_CASES], ids=[c[0] for c in MESH_CASES])
def test_bad_mesh_in_scene_names_scene_key_and_mesh(tmp_path, capsys, name, data, why):
    _obj(tmp_path, data(), name)
    text = SCENE.replace('primitive = "sphere"\nsubdivisions = 2\n', f'path = "{name}"\n')
    code, out, err = run_cli(capsys, "render", _scene(tmp_path, text), "--out", tmp_path / "out")
    assert code == 2
    assert_one_error_line(err, "s.toml: mesh.path:", name, why)


@pytest.mark.parametrize("what", ["missing", "directory"])
def test_mesh_missing_or_directory(tmp_path, capsys, what):
    if what == "directory":
        (tmp_path / "m.glb").mkdir()
    text = SCENE.replace('primitive = "sphere"\nsubdivisions = 2\n', 'path = "m.glb"\n')
    code, out, err = run_cli(capsys, "render", _scene(tmp_path, text), "--out", tmp_path / "out")
    assert code == 2
    assert_one_error_line(err, "s.toml: mesh.path:", "not a file" if what == "directory" else "file not found", "m.glb")


@pytest.mark.parametrize("case", [c[0] for c in MESH_CASES[:4]] + ["nan vertex", "obj without faces"])
def test_bad_mesh_in_roster_is_an_error_entry(tmp_path, capsys, case):
    """A class whose mesh cannot be read: exit 2, report written, the class's findings are errors
    naming the roster key and the mesh (relative to the roster)."""
    _, name, data, why = next(c for c in MESH_CASES if c[0] == case)
    (tmp_path / name).write_bytes(data())
    path = tmp_path / "roster.toml"
    path.write_text(ROSTER.replace('mesh = "box.glb"\nlabels = "node"', f'mesh = "{name}"'), encoding="utf-8")
    code, out, err = run_cli(capsys, "audit", path, "--out", tmp_path / "out", "--only", "value_gradient")
    assert code == 2
    line = assert_one_error_line(err, "roster.toml: classes.box.mesh:", name, why)
    assert str(tmp_path) not in line.split("roster.toml", 1)[1]
    import json

    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    assert [(c["subject"], c["status"]) for c in rep["checks"]] == [("box", "error")]


# ------------------------------------------------------------------------------ textures

def _texture_scene(tmp_path, file_name, key="albedo_texture"):
    return _scene(tmp_path, SCENE.replace('albedo = "#808080"', f'albedo = "#808080"\n{key} = "{file_name}"'))


TEXTURE_CASES = [
    ("garbage png", lambda: b"\x89PNG" + bytes(100), "cannot read image"),
    ("truncated png", lambda: png_bytes(8, 8, 8, 2)[:40], "cannot read image"),
    ("empty file", lambda: b"", "cannot read image"),
    ("text file", lambda: b"hello\n", "cannot read image"),
]


@pytest.mark.parametrize("data, why", [c[1:] for c in TEXTURE_CASES], ids=[c[0] for c in TEXTURE_CASES])
@pytest.mark.parametrize("key", ["albedo_texture", "specular_mask_texture", "warp"])
def test_bad_texture_names_scene_key_and_file(tmp_path, capsys, data, why, key):
    (tmp_path / "t.png").write_bytes(data())
    code, out, err = run_cli(capsys, "render", _texture_scene(tmp_path, "t.png", key), "--out", tmp_path / "o")
    assert code == 2
    assert_one_error_line(err, f"s.toml: materials.m.{key}:", "t.png", why)


@pytest.mark.parametrize("what", ["missing", "directory", "chmod 000"])
def test_texture_missing_or_unreadable(tmp_path, capsys, what):
    p = tmp_path / "t.png"
    if what == "directory":
        p.mkdir()
    elif what == "chmod 000":
        if os.geteuid() == 0:
            pytest.skip("running as root: chmod 000 does not stop reading (the directory case covers it)")
        p.write_bytes(png_bytes(2, 2, 8, 2))
        p.chmod(0)
    code, out, err = run_cli(capsys, "render", _texture_scene(tmp_path, "t.png"), "--out", tmp_path / "o")
    assert code == 2
    why = {"missing": "file not found", "directory": "not a file", "chmod 000": "cannot read"}[what]
    assert_one_error_line(err, "s.toml: materials.m.albedo_texture:", "t.png", why)


def test_texture_above_the_pixel_limit(tmp_path, capsys, monkeypatch):
    """Decompression-bomb limit: MAX_PIXELS made small; both PIL's own guard (more than twice the
    limit) and readkit's check (above the limit) give the same clear line."""
    monkeypatch.setattr(textures, "MAX_PIXELS", 50)
    for w, h in ((8, 8), (20, 20)):       # 64 px: readkit's check; 400 px: PIL's DecompressionBombError
        (tmp_path / "t.png").write_bytes(png_bytes(w, h, 8, 2))
        code, out, err = run_cli(capsys, "render", _texture_scene(tmp_path, "t.png"), "--out", tmp_path / "o")
        assert code == 2
        assert_one_error_line(err, "materials.m.albedo_texture:", "t.png", "above the safety limit of 50 pixels")
    monkeypatch.undo()


def test_float_image_is_refused_with_its_mode(tmp_path):
    p = tmp_path / "t.tiff"
    Image.fromarray(np.full((2, 3), 2.5, np.float32)).save(p)
    with pytest.raises(ValueError, match=r"^w: .*t.tiff: expected an 8 or 16 bit image .*found mode F$"):
        read_image(p, "w")


# Known values: 8-bit v/255, 16-bit v/65535; colour textures sRGB-decoded except alpha.
CHANNEL_CASES = [(8, 0), (8, 2), (8, 4), (8, 6), (16, 0), (16, 2), (16, 4), (16, 6)]


@pytest.mark.parametrize("bits, colour_type", CHANNEL_CASES)
@pytest.mark.parametrize("colour", [True, False])
def test_texture_bit_depths_and_channels_known_values(tmp_path, bits, colour_type, colour):
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[colour_type]
    top = 255 if bits == 8 else 65535
    rng = np.random.default_rng(bits * 10 + colour_type)
    rows = rng.integers(0, top + 1, size=(3, 5, channels))
    p = tmp_path / "t.png"
    p.write_bytes(png_bytes(5, 3, bits, colour_type, rows))
    got = read_image(p, "tex", colour=colour)
    want = rows / top
    tol = 1e-6                          # 16-bit colour PNGs too: read at full precision, not 8 bits
    if channels == 2 and bits == 16:    # ... and 16-bit grey+alpha as RGBA, the grey repeated
        assert got.shape == (3, 5, 4)
        grey, alpha = want[..., 0], want[..., 1]
        want = np.dstack([grey, grey, grey, alpha])
    else:
        assert got.shape == (3, 5, channels)
    n = 1 if want.shape[2] in (1, 2) else 3
    if colour:
        want = want.copy()
        want[..., :n] = srgb_decode(want[..., :n])
    assert got.dtype == np.float32
    np.testing.assert_allclose(got, want, rtol=0, atol=tol)


def test_palette_png_with_and_without_transparency(tmp_path):
    values = np.array([[0, 64, 128], [192, 255, 10]], np.uint8)
    img = Image.fromarray(values, "L").convert("P")
    img.save(tmp_path / "p.png")
    got = read_image(tmp_path / "p.png", colour=False)
    assert got.shape == (2, 3, 3)
    np.testing.assert_allclose(got[..., 0], values / 255, atol=1e-6)
    img.save(tmp_path / "pt.png", transparency=int(img.getpixel((0, 0))))
    got = read_image(tmp_path / "pt.png", colour=False)
    assert got.shape == (2, 3, 4)
    assert got[0, 0, 3] == 0.0 and (got.reshape(-1, 4)[1:, 3] == 1.0).all()


def test_bilevel_image_is_one_grey_channel(tmp_path):
    Image.fromarray(np.array([[True, False]])).save(tmp_path / "b.png")
    got = read_image(tmp_path / "b.png", colour=False)
    assert got.shape == (1, 2, 1) and got[..., 0].tolist() == [[1.0, 0.0]]


# ------------------------------------------------------------------------------ roster files

ROSTER_CASES = [
    ("invalid toml", _edit('name = "mini"', 'name = "mini'), ["roster.toml: invalid TOML", "line 1"]),
    ("unknown top key", lambda t: "colour_sapce = 1\n" + t, ["roster.toml: colour_sapce: unknown key"]),
    ("unknown class key", _edit('material = "cloth"\n', 'material = "cloth"\nmesh_scale = 2\n'),
     ["roster.toml: classes.box.mesh_scale: unknown key"]),
    ("wrong type", _edit("spp = 1", 'spp = "1"'), ["roster.toml: quality.spp: expected an integer, found '1'"]),
    ("spp 0", _edit("spp = 1", "spp = 0"), ["quality.spp: expected a value >= 1, found 0"]),
    ("image height 0", _edit("height_px = 32", "height_px = 0"), ["quality.height_px: expected a value >= 2"]),
    ("negative exponent", _edit('[materials.boots]\nalbedo = "#202020"', '[materials.boots]\nalbedo = "#202020"\nexponent = -1'),
     ["roster.toml: materials.boots.exponent: expected a value > 0.0, found -1"]),
    ("no classes", lambda t: t.split("[classes.box]")[0], ["roster.toml: classes: missing"]),
    ("no teams", lambda t: t.split("[teams.red]")[0] + "[classes.box]" + t.split("[classes.box]")[1],
     ["roster.toml: teams: missing"]),
    ("scale overflows", _edit('labels = "node"', 'labels = "node"\nscale = 1e300'),
     ["roster.toml: classes.box.scale: expected a scale in [1e-12, 1e+12], found 1e+300"]),
]


@pytest.mark.parametrize("edit, needles", [c[1:] for c in ROSTER_CASES], ids=[c[0] for c in ROSTER_CASES])
def test_bad_roster_is_one_line_naming_file_and_key(tmp_path, capsys, edit, needles):
    path = write_roster(tmp_path, edit(ROSTER))
    code, out, err = run_cli(capsys, "audit", path, "--out", tmp_path / "out")
    assert code == 2
    assert_one_error_line(err, *needles)
    assert not (tmp_path / "out").exists()


def test_good_roster_audits(tmp_path, capsys):
    path = write_roster(tmp_path)
    code, out, err = run_cli(capsys, "audit", path, "--out", tmp_path / "out", "--only", "value_gradient")
    assert code in (0, 1), err
    assert "readkit: error" not in err and (tmp_path / "out" / "report.json").is_file()


@pytest.mark.parametrize("what", ["missing", "directory", "not utf-8"])
def test_roster_path_missing_or_unreadable(tmp_path, capsys, what):
    path = tmp_path / "roster.toml"
    if what == "directory":
        path.mkdir()
    elif what == "not utf-8":
        path.write_bytes(b'name = "\xff\xfe"\n')
    code, out, err = run_cli(capsys, "audit", path, "--out", tmp_path / "out")
    assert code == 2
    assert_one_error_line(err, "roster.toml", {"missing": "not found", "directory": "not found",
                                                "not utf-8": "not UTF-8"}[what])


# ------------------------------------------------------------------------------ image manifests

def _manifest(tmp_path, image_bytes: bytes, extra="") -> Path:
    (tmp_path / "a.png").write_bytes(image_bytes)
    p = tmp_path / "manifest.toml"
    p.write_text('name = "shots"\n[[images]]\nclass = "scout"\nteam = "red"\nimage = "a.png"\n' + extra)
    return p


@pytest.mark.parametrize("data, why", [c[1:] for c in TEXTURE_CASES], ids=[c[0] for c in TEXTURE_CASES])
def test_bad_image_in_manifest_becomes_error_entries(tmp_path, capsys, data, why):
    code, out, err = run_cli(capsys, "audit", _manifest(tmp_path, data()), "--out", tmp_path / "out")
    assert code == 2
    assert_one_error_line(err, "a.png", why)
    import json

    rep = json.loads((tmp_path / "out" / "report.json").read_text())
    scout = nonempty([c["status"] for c in rep["checks"] if c["subject"] == "scout"], "findings for scout")
    assert set(scout) <= {"error", "incomplete"}
    assert any(c["status"] == "error" for c in rep["checks"])


@pytest.mark.parametrize("extra, needles", [
    ("view = \"top\"\n", ["manifest.toml: images[0].view: expected one of"]),
    ("colour = 1\n", ["manifest.toml: images[0].colour: unknown key"]),
    ("labels = \"nope.png\"\nlabel_names = [\"a\"]\n", ["manifest.toml: images[0].labels: file not found"]),
    ("labels = \"a.png\"\n", ["manifest.toml: images[0].label_names: missing"]),
])
def test_bad_manifest_entries(tmp_path, capsys, extra, needles):
    code, out, err = run_cli(capsys, "audit", _manifest(tmp_path, png_bytes(4, 4, 8, 6), extra), "--out", tmp_path / "o")
    assert code == 2
    assert_one_error_line(err, *needles)


# ------------------------------------------------------------------------------ CLI arguments

@pytest.mark.parametrize("argv, needles", [
    (["render", "{scene}", "--aov", "normals"], ["--aov normals: expected one of"]),
    (["render", "{scene}", "--threads", "-1"], ["--threads: expected an integer >= 0"]),
    (["render", "{scene}", "--threads", "two"], ["argument --threads: invalid int value: 'two'"]),
    (["render", "{dir}"], ["cannot read"]),
    (["render", "{tmp}/nope.toml"], ["nope.toml: file not found"]),
    (["audit", "{roster}", "--only", "rim"], ["--only: unknown check id 'rim'"]),
    (["audit", "{roster}", "--fail-on", "new"], ["--fail-on new: needs --baseline"]),
    (["audit", "{roster}", "--fail-on", "some"], ["argument --fail-on: invalid choice"]),
    (["audit", "{roster}", "--baseline", "{tmp}/old.json"], ["old.json"]),
    (["audit", "{roster}", "--baseline", "{scene}"], ["s.toml"]),
    (["audit", "{roster}", "--colour"], ["unrecognized arguments: --colour"]),
    (["nope"], ["invalid choice: 'nope'"]),
])
def test_bad_cli_arguments(tmp_path, capsys, argv, needles):
    scene = _scene(tmp_path, SCENE)
    roster = write_roster(tmp_path)
    argv = [a.format(scene=scene, roster=roster, tmp=tmp_path, dir=tmp_path) for a in argv]
    code, out, err = run_cli(capsys, *argv, *(["--out", tmp_path / "out"] if argv[0] in ("render", "audit") else []))
    assert code == 2
    line = [ln for ln in err.splitlines() if "error:" in ln]
    assert len(line) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in line[0]


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_lets_the_exception_through(tmp_path, capsys, where):
    path = _scene(tmp_path, SCENE.replace("spp = 1", "spp = 0"))
    argv = ["--debug", "render", str(path)] if where == "before" else ["render", "--debug", str(path)]
    with pytest.raises(ValueError, match=r"s.toml: camera.spp: expected a value >= 1, found 0"):
        main(argv)


def test_unexpected_exception_is_one_line_and_debug_shows_it(tmp_path, capsys, monkeypatch):
    """A bug (not a ValueError) still gives one line without --debug; --debug lets it through."""
    import reference_shading.render as render_mod

    def boom(*a, **k):
        raise RuntimeError("embree\nexploded")
    monkeypatch.setattr(render_mod, "render", boom)
    path = _scene(tmp_path, SCENE)
    code, out, err = run_cli(capsys, "render", path, "--out", tmp_path / "o")
    assert code == 2
    line = assert_one_error_line(err, "internal error (RuntimeError: embree exploded)", "--debug")
    assert re.fullmatch(r"readkit: error: .*", line)
    with pytest.raises(RuntimeError, match="embree"):
        main(["--debug", "render", str(path), "--out", str(tmp_path / "o")])


@pytest.mark.parametrize("label_bytes, needles", [
    (lambda: b"\x89PNG" + bytes(60), ["manifest.toml: images[0].labels: l.png: cannot read label map"]),
    (lambda: png_bytes(4, 4, 8, 2), ["images[0].labels: l.png: label map must be an 8-bit grey or palette PNG, found mode RGB"]),
    (lambda: png_bytes(3, 4, 8, 0), ["images[0].labels: label map l.png is 3x4, image a.png is 4x4"]),
    (lambda: png_bytes(4, 4, 8, 0, np.full((4, 4, 1), 9)), ["images[0].labels: l.png: label map holds index 9"]),
], ids=["garbage", "RGB", "size mismatch", "index out of range"])
def test_bad_label_map_names_the_labels_key(tmp_path, capsys, label_bytes, needles):
    (tmp_path / "l.png").write_bytes(label_bytes())
    path = _manifest(tmp_path, png_bytes(4, 4, 8, 6), 'labels = "l.png"\nlabel_names = ["body"]\n')
    code, out, err = run_cli(capsys, "audit", path, "--out", tmp_path / "o")
    assert code == 2
    assert_one_error_line(err, *needles)


def test_label_map_above_the_pixel_limit(tmp_path, capsys, monkeypatch):
    """Image and label map above MAX_PIXELS (made small): PIL's decompression-bomb warning (above
    the limit) and error (above twice the limit) both give one clear line naming the file."""
    monkeypatch.setattr(textures, "MAX_PIXELS", 10)
    for side in (4, 8):
        (tmp_path / "l.png").write_bytes(png_bytes(side, side, 8, 0))
        path = _manifest(tmp_path, png_bytes(side, side, 8, 6), 'labels = "l.png"\nlabel_names = ["body"]\n')
        code, out, err = run_cli(capsys, "audit", path, "--out", tmp_path / "o")
        assert code == 2
        line = assert_one_error_line(err, "manifest.toml: images[0].", "above the safety limit of 10 pixels")
        assert "a.png" in line or "l.png" in line
    (tmp_path / "big.png").write_bytes(png_bytes(8, 8, 8, 0))
    from readkit.inputs.image_manifest import read_label_map

    with pytest.raises(ValueError, match=r"^w: label map is above the safety limit of 10 pixels$"):
        read_label_map(tmp_path / "big.png", 1, "w")
    (tmp_path / "big.png").write_bytes(png_bytes(4, 4, 8, 0))
    with pytest.raises(ValueError, match=r"^w: label map is (4x4, )?above the safety limit of 10 pixels$"):
        read_label_map(tmp_path / "big.png", 1, "w")
