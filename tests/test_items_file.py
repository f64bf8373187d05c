"""The item file (readkit.inputs.items) and the Source readers it uses (readkit.inputs.source_formats):
validation errors name file and key; SMD, DMX, VMT, VTF written here are read back with the known
values; oversized or escaping inputs are refused before they are loaded."""
from __future__ import annotations

import os
import re
import struct
from pathlib import Path

import numpy as np
import pytest

from assets import write_roster
from readkit.examples.source_files import write_dmx, write_smd, write_vmt, write_vtf
from readkit.inputs.items import LIMITS, load_items, placed
from readkit.inputs.roster import load_roster
from readkit.inputs.source_formats import Refused, confined, read_mesh, read_texture, read_texture_source, read_vmt

TRI_V = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]])
TRI_F = np.array([[0, 1, 2], [0, 2, 3]])


@pytest.fixture()
def folder(tmp_path):
    write_roster(tmp_path)
    write_smd(tmp_path / "cap.smd", TRI_V, TRI_F, "cap")
    return tmp_path


def roster(folder):
    return load_roster(folder / "roster.toml")


def items(folder, text):
    (folder / "items.toml").write_text(text)
    return load_items(folder / "items.toml", roster(folder))


CAP = '[items.cap]\nmesh = "cap.smd"\nkind = "hat"\nmaterial = "cloth"\n'


def test_smd_read_back(tmp_path):
    g = read_mesh(write_smd(tmp_path / "a.smd", TRI_V, TRI_F, "Cap"), "k")
    assert len(g.faces) == 2 and g.material_names == ["cap"] and g.part_names == ["item"]
    np.testing.assert_allclose(g.vertices[g.faces[1]], TRI_V[[0, 2, 3]])


def test_dmx_read_back(tmp_path):
    quad = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    from srctools import dmx
    from srctools.math import Vec
    # a quad face (4 indices then -1) is fanned into two triangles
    g = read_mesh(write_dmx(tmp_path / "a.dmx", TRI_V, TRI_F, "cap"), "k")
    assert len(g.faces) == 2 and g.material_names == ["cap"]
    np.testing.assert_allclose(g.vertices[g.faces[1]], TRI_V[[0, 2, 3]])
    root = dmx.Element("m", "DmeModel")
    mesh, state, fs = dmx.Element("m", "DmeMesh"), dmx.Element("b", "DmeVertexData"), dmx.Element("f", "DmeFaceSet")
    state["positions"] = dmx.Attribute.array("positions", dmx.ValueType.VEC3, [Vec(*v) for v in quad])
    state["positionsIndices"] = dmx.Attribute.array("positionsIndices", dmx.ValueType.INT, [0, 1, 2, 3])
    fs["faces"] = dmx.Attribute.array("faces", dmx.ValueType.INT, [0, 1, 2, 3, -1])
    mesh["bindState"] = state
    mesh["faceSets"] = dmx.Attribute.array("faceSets", dmx.ValueType.ELEMENT, [fs])
    root["mesh"] = mesh
    with (tmp_path / "q.dmx").open("wb") as f:
        root.export_binary(f)
    g = read_mesh(tmp_path / "q.dmx", "k")
    assert len(g.faces) == 2
    np.testing.assert_allclose(g.vertices.reshape(2, 3, 3)[1], quad[[0, 2, 3]])


def test_vtf_and_vmt_read_back(tmp_path):
    img = np.zeros((4, 8, 3), np.uint8)
    img[..., 0] = 255
    img[0, 0] = (0, 255, 0)
    write_vtf(tmp_path / "tex.vtf", img)
    write_vmt(tmp_path / "cap.vmt", "tex", color2=(1, 0.5, 0.25))
    vmt = read_vmt(tmp_path / "cap.vmt", tmp_path, "k")
    assert vmt["basetexture"] == (tmp_path / "tex.vtf").resolve() and vmt["color2"] == (1.0, 0.5, 0.25)
    t = read_texture(vmt["basetexture"], "k")
    assert t.shape == (4, 8, 3)
    np.testing.assert_allclose(t[0, 0], [0, 1, 0], atol=1e-6)       # sRGB 255 -> linear 1, row 0 on top
    np.testing.assert_allclose(t[2, 5], [1, 0, 0], atol=1e-6)


@pytest.mark.parametrize("name, mode", [("rgb.png", "RGB"), ("rgba.png", "RGBA"), ("grey.png", "L"),
                                        ("greya.png", "LA"), ("pal.png", "P"), ("rgb.tga", "RGB"),
                                        ("deep.png", "RGB16"), ("tex.vtf", "VTF")])
def test_texture_source_linear_is_read_texture_exactly(tmp_path, name, mode):
    """The file's bytes kept for the worker give read_texture's float32 bit for bit (every code),
    for each decoder; 16-bit keeps its full precision; the pickled form leaves the linear cache."""
    import pickle

    from PIL import Image

    codes = np.arange(256 * 3, dtype=np.uint16).reshape(16, 16, 3) % 256
    img = np.ascontiguousarray(codes.astype(np.uint8))
    path = tmp_path / name
    if mode == "VTF":
        write_vtf(path, img)
    elif mode == "RGB16":
        import cv2
        cv2.imwrite(str(path), (codes.astype(np.uint16) * 257 + 3)[..., ::-1])
    elif mode == "P":
        Image.fromarray(img[..., 0], "L").convert("P").save(path)
    elif mode in ("L", "LA"):
        Image.fromarray(img[..., 0], "L").convert(mode).save(path)
    else:
        Image.fromarray(img, "RGB").convert(mode).save(path)
    source = read_texture_source(path, "k")
    expected = read_texture(path, "k")
    assert source.shape == expected.shape
    assert (source.data is None) == (mode == "RGB16")
    if mode != "RGB16":
        assert source.data == path.read_bytes() and source._linear is None     # the file travels, not texels
    got = pickle.loads(pickle.dumps(source)).linear()
    assert got.dtype == np.float32 and np.array_equal(got, expected)
    if mode != "RGB16":
        assert pickle.loads(pickle.dumps(source))._linear is None


def test_texture_source_errors_are_read_textures(tmp_path):
    (tmp_path / "bad.png").write_bytes(b"not a png")
    with pytest.raises(Exception) as want:
        read_texture(tmp_path / "bad.png", "k.texture")
    with pytest.raises(type(want.value), match=re.escape(str(want.value))):
        read_texture_source(tmp_path / "bad.png", "k.texture")


def test_vtf_header_size_refused_before_loading(tmp_path):
    data = bytearray(write_vtf(tmp_path / "t.vtf", np.zeros((4, 4, 3), np.uint8)).read_bytes())
    data[16:20] = struct.pack("<HH", 65535, 65535)          # width, height in the header
    (tmp_path / "big.vtf").write_bytes(bytes(data))
    with pytest.raises(Refused, match="65535x65535"):
        read_texture(tmp_path / "big.vtf", "k")


def test_paths_confined(tmp_path):
    (tmp_path / "sub").mkdir()
    assert confined(tmp_path, "sub/x.png", "k") == (tmp_path / "sub" / "x.png").resolve()
    for bad in ("../x.png", "/etc/passwd", "sub/../../x", "http://example.com/x.png"):
        with pytest.raises(Refused):
            confined(tmp_path / "sub", bad, "k")
    os.symlink("/etc", tmp_path / "link")
    with pytest.raises(Refused, match="outside"):
        confined(tmp_path, "link/passwd", "k")
    write_vmt(tmp_path / "sub" / "m.vmt", "../../secret")
    with pytest.raises(Refused, match="outside"):
        read_vmt(tmp_path / "sub" / "m.vmt", tmp_path / "sub", "k")


def test_item_file_defaults_and_variants(folder):
    write_vtf(folder / "red.vtf", np.full((4, 4, 3), 200, np.uint8))
    f = items(folder, CAP + '[items.cap.teams.red]\ntexture = "red.vtf"\n[items.cap.teams.blu]\ntint = "#0000FF"\n'
              '[limits.hat]\ntriangles = 10\n')
    cap = f.items["cap"]
    assert cap.classes == ["box"] and cap.kind == "hat" and cap.error is None
    assert cap.limits == {**LIMITS["hat"], "triangles": 10}
    assert cap.variants["red"].texture.shape == (4, 4, 3) and cap.variants["red"].tint is None
    assert cap.variants["blu"].texture is None and cap.variants["blu"].tint == (0.0, 0.0, 1.0)
    assert f.views == ["front"]


def test_thresholds_override_an_item_checks_defaults(folder):
    from readkit.analyzers import item_analyzers

    f = items(folder, CAP + "[thresholds.item_technical]\ngood = 0.5\npoor = 0.8\n"
              "[thresholds.item_team.hue_error]\ngood = 10\npoor = 20\n")
    checks = item_analyzers()
    tech, team = f.grading(checks["item_technical"])["over_limit"], f.grading(checks["item_team"])["hue_error"]
    assert (tech.good, tech.poor, tech.metric) == (0.5, 0.8, "over_limit")
    assert (team.good, team.poor) == (10, 20)
    palette = f.grading(checks["item_palette"])["extreme_share"]            # not named: the default
    assert (palette.good, palette.poor) == (0.1, 0.3)


def test_placement_rotation_scale_offset(folder):
    f = items(folder, CAP + "rotation = [0, 90, 0]\nscale = 2.0\noffset = [0, 1, 0]\n")
    spec = roster(folder).classes["box"]
    v = placed(f.items["cap"], spec).vertices
    # (1,0,0) turned 90° about +Y is (0,0,-1); x2; +1 in y
    np.testing.assert_allclose(v[f.items["cap"].geometry.faces[0][1]], [0, 1, -2], atol=1e-12)


@pytest.mark.parametrize("text, key", [
    ('[items.cap]\nkind = "hat"\nmaterial = "cloth"\n', "items.cap.mesh: missing"),
    ('[items.cap]\nmesh = "cap.smd"\nkind = "cape"\nmaterial = "cloth"\n', "items.cap.kind"),
    (CAP + 'classes = ["heavy"]\n', "items.cap.classes[0]: expected a roster class"),
    ('[items.cap]\nmesh = "cap.smd"\nkind = "hat"\nmaterial = "silk"\n', "items.cap.material: expected a roster material"),
    ('[items.cap]\nmesh = "cap.smd"\nkind = "hat"\n', "items.cap: expected material"),
    (CAP + "colour = 1\n", "items.cap"),
    (CAP + '[items.cap.teams.green]\ntint = "#00FF00"\n', "items.cap.teams.green"),
    (CAP + '[items.cap.teams.red]\ntint = "pink"\n', "items.cap.teams.red.tint"),
    (CAP + "offset = [1, 2]\n", "items.cap.offset"),
    (CAP + "[limits.hat]\ntriangles = -4\n", "limits.hat.triangles"),
    (CAP + "[limits.shoe]\ntriangles = 4\n", "limits"),
    (CAP + "[thresholds.silhouette]\ngood = 0.1\npoor = 0.2\n", "thresholds.silhouette: unknown check id"),
    (CAP + "[thresholds.item_team.hue]\ngood = 1\npoor = 2\n", "thresholds.item_team.hue: unknown metric"),
    (CAP + "[thresholds.item_palette]\ngood = 0.1\n", "thresholds.item_palette.poor: missing"),
    (CAP + "[thresholds.item_noise]\ngood = 2\npoor = 4\nworst = 9\n", "thresholds.item_noise"),
    ('name = "x"\n', "items: expected at least one"),
])
def test_item_file_errors_name_file_and_key(folder, text, key):
    with pytest.raises(ValueError) as exc:
        items(folder, text)
    msg = str(exc.value)
    assert msg.startswith(str(folder / "items.toml") + ": ") and key in msg and "\n" not in msg


def test_items_read_two_at_a_time_keep_file_order_and_the_first_error(folder):
    # load_items reads the items' files on READ_THREADS threads: the items come back in the file's
    # order, and of two malformed items the error is the first one's, as when read one by one
    names = [f"i{k:02d}" for k in range(12)]
    text = "".join(CAP.replace("[items.cap]", f"[items.{n}]") for n in names)
    assert list(items(folder, text).items) == names
    bad = text.replace('[items.i03]\nmesh = "cap.smd"\nkind = "hat"', '[items.i03]\nmesh = "cap.smd"\nkind = "cape"')
    bad = bad.replace('[items.i07]\nmesh = "cap.smd"\nkind = "hat"\nmaterial = "cloth"',
                      '[items.i07]\nmesh = "cap.smd"\nkind = "hat"\nmaterial = "silk"')
    with pytest.raises(ValueError, match=r"items\.i03\.kind"):
        items(folder, bad)


@pytest.mark.parametrize("mesh, why", [("missing.smd", "file not found"), ("../cap.smd", "outside"),
                                       ("cap.txt", "expected a mesh file")])
def test_unreadable_item_is_its_error_entry(folder, mesh, why):
    (folder / "cap.txt").write_text("x")
    f = items(folder, CAP.replace("cap.smd", mesh) + '[items.ok]\nmesh = "cap.smd"\nkind = "hat"\nmaterial = "cloth"\n')
    assert why in f.items["cap"].error and "items.cap.mesh" in f.items["cap"].error
    assert f.items["ok"].error is None and f.items["ok"].geometry is not None


def test_oversized_files_refused(folder, monkeypatch):
    from readkit.inputs import source_formats
    monkeypatch.setattr(source_formats, "MAX_FILE_BYTES", 100)
    with pytest.raises(Refused, match="above the limit"):
        read_mesh(folder / "cap.smd", "k")
