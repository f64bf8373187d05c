"""Broken inputs say what is wrong in words, and one broken class never stops the others
(ARCHITECTURE.md, "Inputs are untrusted"): unreadable textures, damaged meshes, bad sidecars.
"""
from __future__ import annotations

import json
import os
import struct
from pathlib import Path

import numpy as np
import pytest
import trimesh

from assets import ROSTER, SCENE, assert_one_error_line, box_glb, png_bytes, run_cli
from readkit.inputs.roster import UnreadableMaterial, load_roster
from reference_shading.meshio import load_geometry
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


# ------------------------------------------------------------------------------ mesh files

GLB = trimesh.creation.box().export(file_type="glb")


def _glb_with_json(text: bytes) -> bytes:
    """A GLB container (12-byte header, one JSON chunk) around `text`, every length right."""
    chunk = struct.pack("<I", len(text)) + b"JSON" + text
    return b"glTF" + struct.pack("<II", 2, 12 + len(chunk)) + chunk


def _ascii_ply() -> bytes:
    return trimesh.creation.box().export(file_type="ply", encoding="ascii")


def _ply_face_out_of_range() -> bytes:
    head, body = _ascii_ply().split(b"end_header\n")
    lines = body.split(b"\n")
    first_face = next(i for i, line in enumerate(lines) if line.startswith(b"3 "))
    lines[first_face] = b"3 0 1 99"
    return head + b"end_header\n" + b"\n".join(lines)


VERTICES = b"v 0 0 0\nv 1 0 0\nv 0 1 0\n"
PLY_VERTICES_ONLY = (b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                     b"property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n")
MESHES = [
    ("truncated glb", "m.glb", lambda: GLB[:400], f"truncated GLB (400 of the {len(GLB)} bytes its header declares)"),
    ("glb header only", "m.glb", lambda: GLB[:12], f"truncated GLB (12 of the {len(GLB)} bytes its header declares)"),
    ("not a glb", "m.glb", lambda: b"PK\x03\x04" + bytes(60), "not a GLB file (it does not start with 'glTF')"),
    ("glb json damaged", "m.glb", lambda: _glb_with_json(b'{"asset": }  '),
     "truncated or corrupt GLB (invalid JSON at character 10: Expecting value)"),
    ("gltf not an object", "m.gltf", lambda: b"[1, 2, 3]", "corrupt glTF (its JSON is a list, not an object)"),
    ("gltf buffer missing", "m.gltf",
     lambda: b'{"asset": {"version": "2.0"}, "buffers": [{"uri": "gone.bin", "byteLength": 12}]}',
     "refers to a file that is not there (gone.bin)"),
    ("obj face out of range", "m.obj", lambda: VERTICES + b"f 1 2 3\nf 1 2 9\n",
     "face 2 (line 5) refers to vertex 9 of 3"),
    ("obj negative face index", "m.obj", lambda: VERTICES + b"f 1 2 -4\n",
     "face 1 (line 4) refers to vertex -4 of 3"),
    ("obj word for a number", "m.obj", lambda: b"v 0 0 x\n" + VERTICES + b"f 1 2 3\n",
     "line 1: expected numbers after 'v', found 'v 0 0 x'"),
    ("obj not utf-8", "m.obj", lambda: b"v 0 0 0\n\xff\xfe\n", "not UTF-8 text (byte 8); an OBJ file is text"),
    ("obj empty", "m.obj", lambda: b"", "empty file"),
    ("obj no faces", "m.obj", lambda: VERTICES, "no triangles (the file has no faces)"),
    ("random bytes ply", "m.ply", lambda: np.random.default_rng(3).bytes(300),
     "not a PLY file (it does not start with a 'ply' line)"),
    ("ply header no faces", "m.ply", lambda: PLY_VERTICES_ONLY, "no triangles (the file has no faces)"),
    ("ply header cut", "m.ply", lambda: PLY_VERTICES_ONLY[:60], "truncated PLY (its header has no end_header line)"),
    ("ply body cut", "m.ply", lambda: PLY_VERTICES_ONLY[:-12],
     "truncated PLY (1 of the 3 lines of data its header declares)"),
    ("ply face out of range", "m.ply", _ply_face_out_of_range,
     "face 0 of node 'm.ply' refers to vertex 99 of 8 (counting from 0)"),
]


@pytest.mark.parametrize("name, data, what", [m[1:] for m in MESHES], ids=[m[0] for m in MESHES])
def test_mesh_read_errors_say_what_is_wrong(tmp_path, name, data, what):
    p = tmp_path / name
    p.write_bytes(data())
    with pytest.raises(ValueError) as info:
        load_geometry(p)
    assert str(info.value) == f"{p}: {what}"


def test_missing_mesh_and_unknown_format(tmp_path):
    with pytest.raises(ValueError, match=r"^/.*m\.obj: file not found$"):
        load_geometry(tmp_path / "m.obj")
    (tmp_path / "m.fbx").write_bytes(b"Kaydara FBX Binary  \x00")
    with pytest.raises(ValueError, match=r"^/.*m\.fbx: cannot read \.fbx as a mesh \(.*\); readkit reads OBJ"):
        load_geometry(tmp_path / "m.fbx")


# ------------------------------------------------------------------------------ meshes and sidecars in a roster

def test_unreadable_mesh_is_named_by_the_class_mesh_key(tmp_path, capsys):
    (tmp_path / "bad.obj").write_bytes(VERTICES + b"f 1 2 9\n")
    path = _roster_with(tmp_path, TWO_CLASSES.replace('[classes.skinned]\nmesh = "box.glb"\nlabels = "node"',
                                                      '[classes.skinned]\nmesh = "bad.obj"'))
    code, err, checks = _audit(capsys, tmp_path, path)
    assert code == 2
    assert checks[("skinned", None, "error")] == ("roster.toml: classes.skinned.mesh: bad.obj: "
                                                  "face 1 (line 4) refers to vertex 9 of 3")
    assert checks[("box", "red", "pass")] is None


SIDECARS = [("not json", b"{faces: []}", "box.parts.json: part sidecar is not valid JSON "
                                         "(Expecting property name enclosed in double quotes at line 1, column 2)"),
            ("not utf-8", b'{"faces": ["\xff"]}', "box.parts.json: part sidecar is not UTF-8 text (byte 12)"),
            ("too few labels", b'{"faces": ["chest"]}',
             "box.parts.json: 'faces' must list one label per face of box.glb (24), got 1")]


@pytest.mark.parametrize("data, what", [s[1:] for s in SIDECARS], ids=[s[0] for s in SIDECARS])
@pytest.mark.parametrize("labels", ["sidecar", "auto"])
def test_sidecar_errors_are_named_by_the_sidecar_key(tmp_path, capsys, data, what, labels):
    """Given (labels = "sidecar", sidecar = ...) or found next to the mesh (labels = "auto"), a bad
    sidecar is reported under classes.<c>.sidecar, not .mesh; the other class is audited."""
    (tmp_path / "box.parts.json").write_bytes(data)
    own = 'labels = "sidecar"\nsidecar = "box.parts.json"' if labels == "sidecar" else 'labels = "auto"'
    text = TWO_CLASSES.replace('[classes.skinned]\nmesh = "box.glb"\nlabels = "node"',
                               f'[classes.skinned]\nmesh = "box.glb"\n{own}')
    box_glb(tmp_path / "other.glb")       # the roster loads a mesh file once, whatever a class's labels
    text = text.replace('[classes.box]\nmesh = "box.glb"', '[classes.box]\nmesh = "other.glb"')
    code, err, checks = _audit(capsys, tmp_path, _roster_with(tmp_path, text))
    assert code == 2
    assert checks[("skinned", None, "error")] == f"roster.toml: classes.skinned.sidecar: {what}"
    assert checks[("box", "red", "pass")] is None


# ------------------------------------------------------------------------------ the output folder

def _inputs(tmp_path) -> dict:
    """command -> its input file (a roster for audit and bench, a scene for render)."""
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE, encoding="utf-8")
    return {"audit": _roster_with(tmp_path, ROSTER), "bench": tmp_path / "roster.toml", "render": scene}


@pytest.fixture
def work_started(monkeypatch):
    """The first step of each command's work, recorded instead of run."""
    import readkit.audit.bench
    import readkit.commands.audit
    import reference_shading.scene_io

    calls = []
    for module, name in ((readkit.commands.audit, "run_audit"), (readkit.audit.bench, "run_bench"),
                         (reference_shading.scene_io, "load_scene")):
        monkeypatch.setattr(module, name, lambda *a, _name=name, **k: calls.append(_name))
    return calls


@pytest.mark.parametrize("command", ["audit", "bench", "render"])
@pytest.mark.parametrize("case, out, why", [
    ("a file", "taken", "taken: expected an output folder, found a file"),
    ("under a file", "taken/sub/dir", "taken/sub/dir: cannot create the output folder: {tmp}/taken is a file"),
    ("no permission", "ro/out", "ro/out: cannot write the output folder: no permission to write in {tmp}/ro"),
])
def test_output_folder_is_checked_before_any_work(tmp_path, capsys, monkeypatch, work_started, command, case, out,
                                                  why):
    """--out that is a file, is under a file, or cannot be written: exit 2 at once, one line naming
    the folder as given (no temporary file), nothing loaded, rendered or created. "no permission"
    makes os.access say no for the folder (the tests run as root, where chmod does not stop writes;
    test_read_only_output_parent does it with chmod)."""
    (tmp_path / "taken").write_text("not a folder")
    (tmp_path / "ro").mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: Path(p) != tmp_path / "ro" and real_access(p, mode))
    code, _, err = run_cli(capsys, command, _inputs(tmp_path)[command], "--out", tmp_path / out)
    assert code == 2
    line = assert_one_error_line(err, f"readkit: error: {tmp_path}/{why.format(tmp=tmp_path)}")
    assert ".tmp" not in line and work_started == []
    assert not (tmp_path / "ro" / "out").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="running as root: chmod 0o555 does not stop writes")
@pytest.mark.parametrize("command", ["audit", "bench", "render"])
def test_read_only_output_parent(tmp_path, capsys, work_started, command):
    (tmp_path / "ro").mkdir()
    (tmp_path / "ro").chmod(0o555)
    try:
        code, _, err = run_cli(capsys, command, _inputs(tmp_path)[command], "--out", tmp_path / "ro" / "out")
    finally:
        (tmp_path / "ro").chmod(0o755)
    assert code == 2 and work_started == []
    assert_one_error_line(err, f"{tmp_path}/ro/out: cannot write the output folder: no permission to write in")


def test_a_writable_output_folder_is_created_by_the_write_not_the_check(tmp_path):
    from readkit.files import check_writable_dir

    check_writable_dir(tmp_path / "new" / "deeper")
    check_writable_dir(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_a_late_write_failure_names_the_file_not_its_temporary(tmp_path, monkeypatch):
    """Should the folder stop being writable after the check, the error still names report.json."""
    import tempfile

    from readkit.files import write_atomic
    from readkit.messages import one_line

    def refuse(dir, prefix, suffix):
        raise PermissionError(13, "Permission denied", f"{dir}/{prefix}x1y2z3{suffix}")

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    with pytest.raises(OSError) as info:
        write_atomic(tmp_path / "report.json", "{}")
    assert one_line(info.value) == f"{tmp_path / 'report.json'}: Permission denied"
