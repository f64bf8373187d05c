"""Mesh loading: OBJ+MTL with groups and a texture, GLB with named nodes, PLY with a sidecar.

Each test writes its own tiny asset; expected labels, uvs and colours are written out by hand.
"""
import json
import struct

import numpy as np
import pytest
import trimesh
from PIL import Image

from assets import nonempty, srgb_decode
from reference_shading.meshio import geometry_from_trimesh, load_geometry, merge_geometries


OBJ = """mtllib figure.mtl
v 0 0 0
v 1 0 0
v 0 1 0
v 1 1 0
v 0 0 1
v 1 0 1
vt 0 0
vt 1 0
vt 0 1
vt 1 1
vn 0 0 1
g chest
usemtl red_cloth
f 1/1/1 2/2/1 3/3/1
f 2/2/1 4/4/1 3/3/1
g head
usemtl skin
f 1/1/1 5/3/1 6/4/1
"""
MTL = """newmtl red_cloth
Kd 0.5 0.2 0.1
map_Kd cloth.png
newmtl skin
Kd 0.9 0.7 0.6
"""


@pytest.fixture
def obj_path(tmp_path):
    Image.fromarray(np.array([[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [128, 128, 128]]], np.uint8)).save(
        tmp_path / "cloth.png")
    (tmp_path / "figure.mtl").write_text(MTL)
    (tmp_path / "figure.obj").write_text(OBJ)
    return tmp_path / "figure.obj"


def face_centroids(g):
    return g.vertices[g.faces].mean(axis=1)


def test_obj_groups_materials_uv_and_texture(obj_path):
    g = load_geometry(obj_path)                       # auto: two groups -> node (group) names
    assert sorted(g.part_names) == ["chest", "head"]
    c = face_centroids(g)
    labels = [g.part_names[i] for i in g.face_part]
    # the head triangle is the only one off the z = 0 plane
    for centroid, label in zip(c, nonempty(labels, "faces")):
        assert label == ("head" if centroid[2] > 0.1 else "chest")
    mats = [g.material_names[i] for i in g.face_material]
    assert mats == ["red_cloth" if lab == "chest" else "skin" for lab in labels]
    np.testing.assert_allclose(g.file_materials["skin"]["albedo"], srgb_decode([0.9, 0.7, 0.6]), rtol=1e-12)
    np.testing.assert_allclose(g.file_materials["red_cloth"]["albedo"], srgb_decode([0.5, 0.2, 0.1]), rtol=1e-12)
    tex = g.file_materials["red_cloth"]["albedo_texture"]
    assert tex.dtype == np.float32 and tex.shape == (2, 2, 3)
    np.testing.assert_allclose(tex[0, 0], [1, 0, 0], atol=1e-7)
    np.testing.assert_allclose(tex[1, 1], srgb_decode([128 / 255] * 3), rtol=1e-6)
    assert g.file_materials["skin"]["albedo_texture"] is None
    # uv: vertex (1,1,0) carries vt (1,1); vertex (0,0,1) carries vt (0,1)
    assert g.uv is not None
    for pos, uv in (((1, 1, 0), (1, 1)), ((0, 0, 1), (0, 1)), ((1, 0, 0), (1, 0))):
        rows = np.flatnonzero(np.all(np.isclose(g.vertices, pos), axis=1))
        assert len(rows) >= 1
        np.testing.assert_allclose(g.uv[rows], np.tile(uv, (len(rows), 1)))
    # the file's normals (0,0,1) are used, not recomputed (the head face is vertical)
    np.testing.assert_allclose(g.vertex_normals, np.tile([0, 0, 1.0], (len(g.vertices), 1)))


def test_obj_material_labels_and_up_scale(obj_path):
    g = load_geometry(obj_path, labels="material", up="+Z", scale=2.0)
    assert sorted(g.part_names) == ["red_cloth", "skin"]
    # +Z up -> +Y up: (x, y, z) -> (x, z, -y), then x2; the unit cube corner (1,1,1) -> (2, 2, -2)
    np.testing.assert_allclose(g.bounds, [[0, 0, -2], [2, 2, 0]])
    np.testing.assert_allclose(g.vertex_normals, np.tile([0, 1.0, 0], (len(g.vertices), 1)), atol=1e-12)


def _glb(tmp_path, factor=None):
    scene = trimesh.Scene()
    chest = trimesh.creation.box((1, 1, 1))
    chest.visual = trimesh.visual.TextureVisuals(
        uv=np.tile([[0.25, 0.75]], (len(chest.vertices), 1)),
        material=trimesh.visual.material.PBRMaterial(name="red_cloth", baseColorFactor=[0.5, 0.25, 0.125, 1.0],
                                                     baseColorTexture=Image.new("RGB", (2, 2), (0, 0, 255))))
    head = trimesh.creation.icosphere(1, radius=0.4)
    head.visual = trimesh.visual.TextureVisuals(material=trimesh.visual.material.PBRMaterial(
        name="skin", baseColorFactor=[0.8, 0.6, 0.4, 1.0]))
    scene.add_geometry(chest, node_name="chest", geom_name="chest")
    scene.add_geometry(head, node_name="head", geom_name="head_mesh",
                       transform=trimesh.transformations.translation_matrix([0, 1.0, 0]))
    data = scene.export(file_type="glb")
    if factor is not None:                       # rewrite the JSON chunk with an exact linear factor
        n = struct.unpack("<I", data[12:16])[0]
        doc = json.loads(data[20:20 + n])
        for m in doc["materials"]:
            if m["name"] == "skin":
                m["pbrMetallicRoughness"]["baseColorFactor"] = factor
        js = json.dumps(doc).encode()
        js += b" " * (-len(js) % 4)
        rest = data[20 + n:]
        body = struct.pack("<II", len(js), 0x4E4F534A) + js + rest
        data = struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body
    path = tmp_path / "figure.glb"
    path.write_bytes(data)
    return path, len(chest.faces), len(head.faces)


def test_glb_node_names_transforms_and_linear_factor(tmp_path):
    path, n_chest, n_head = _glb(tmp_path, factor=[0.3, 0.2, 0.1, 1.0])
    g = load_geometry(path)
    assert sorted(g.part_names) == ["chest", "head"]
    labels = np.array([g.part_names[i] for i in g.face_part])
    assert (labels == "chest").sum() == n_chest and (labels == "head").sum() == n_head
    c = face_centroids(g)
    assert np.all(c[labels == "head"][:, 1] > 0.55)         # translated up by 1, radius 0.4
    assert np.all(np.abs(c[labels == "chest"][:, 1]) <= 0.5 + 1e-9)
    # glTF baseColorFactor is linear: taken as written, not decoded
    np.testing.assert_allclose(g.file_materials["skin"]["albedo"], [0.3, 0.2, 0.1], rtol=1e-12)
    np.testing.assert_allclose(g.file_materials["red_cloth"]["albedo"], [128 / 255, 64 / 255, 32 / 255], atol=1e-9)
    np.testing.assert_allclose(g.file_materials["red_cloth"]["albedo_texture"][0, 0], [0, 0, 1], atol=1e-7)
    chest_vertices = np.unique(g.faces[labels == "chest"])
    assert np.allclose(g.uv[chest_vertices][:, 0], 0.25)
    mats = np.array([g.material_names[i] for i in g.face_material])
    assert np.all(mats[labels == "head"] == "skin") and np.all(mats[labels == "chest"] == "red_cloth")


def test_ply_with_sidecar_ranges_and_faces(tmp_path):
    mesh = trimesh.creation.icosphere(1)                      # 80 faces
    path = tmp_path / "ball.ply"
    mesh.export(path)
    (tmp_path / "ball.parts.json").write_text(json.dumps({"ranges": [["feet", 0, 30], ["chest", 30, 80]]}))
    g = load_geometry(path)                                   # auto finds <mesh>.parts.json
    assert g.part_names == ["feet", "chest"]
    np.testing.assert_array_equal(g.face_part, [0] * 30 + [1] * 50)
    np.testing.assert_array_equal(g.faces, mesh.faces)        # file order kept (process=False)
    other = tmp_path / "labels.json"
    other.write_text(json.dumps({"faces": ["a", "b"] * 40}))
    g = load_geometry(path, labels="sidecar", sidecar=other)
    assert g.part_names == ["a", "b"] and g.face_part[:4].tolist() == [0, 1, 0, 1]


@pytest.mark.parametrize("doc,match", [({"ranges": [["a", 0, 30]]}, "unlabelled"),
                                       ({"ranges": [["a", 0, 50], ["b", 40, 80]]}, "overlaps"),
                                       ({"faces": ["a"] * 3}, "one label per face"),
                                       ({"labels": []}, "'faces' or 'ranges'")])
def test_bad_sidecars(tmp_path, doc, match):
    path = tmp_path / "ball.ply"
    trimesh.creation.icosphere(1).export(path)
    (tmp_path / "ball.parts.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=match):
        load_geometry(path)


def test_unreadable_and_empty_files(tmp_path):
    garbage = tmp_path / "junk.glb"
    garbage.write_bytes(b"\x00\x01 definitely not a mesh")
    with pytest.raises(ValueError, match="junk.glb: not a GLB file"):
        load_geometry(garbage)
    with pytest.raises(ValueError, match="missing.obj: file not found"):
        load_geometry(tmp_path / "missing.obj")
    empty = tmp_path / "empty.obj"
    empty.write_text("v 0 0 0\nv 1 0 0\n")
    with pytest.raises(ValueError, match="empty.obj: no triangles"):
        load_geometry(empty)
    nan = tmp_path / "nan.obj"
    nan.write_text("v 0 0 0\nv 1 0 nan\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(ValueError, match="nan.obj: vertices"):
        load_geometry(nan)
    with pytest.raises(ValueError, match="labels"):
        load_geometry(empty, labels="colour")
    with pytest.raises(ValueError, match="up"):
        load_geometry(empty, up="Y")


def test_geometry_from_trimesh_and_merge_reindex_by_name():
    a = geometry_from_trimesh(trimesh.creation.box(), part="chest", material="red")
    b = geometry_from_trimesh(trimesh.creation.icosphere(0), part="head", material="skin")
    c = geometry_from_trimesh(trimesh.creation.box(), part="chest", material="skin")
    g = merge_geometries([a, b, c])
    assert g.part_names == ["chest", "head"] and g.material_names == ["red", "skin"]
    na, nb = len(a.faces), len(b.faces)
    np.testing.assert_array_equal(g.face_part, [0] * na + [1] * nb + [0] * na)
    np.testing.assert_array_equal(g.face_material, [0] * na + [1] * nb + [1] * na)
    np.testing.assert_array_equal(g.faces[na:na + nb], b.faces + len(a.vertices))
    assert len(g.vertices) == 2 * len(a.vertices) + len(b.vertices)
    assert g.uv is None
    with pytest.raises(ValueError, match="no faces"):
        geometry_from_trimesh(trimesh.Trimesh(np.zeros((3, 3)), np.zeros((0, 3), int)))


def test_roster_and_meshio_look_for_the_same_default_sidecar(tmp_path):
    from readkit.inputs.roster import load_roster
    from reference_shading.meshio import default_sidecar

    assert default_sidecar(tmp_path / "fig.glb") == str(tmp_path / "fig.parts.json")
    trimesh.creation.box().export(tmp_path / "fig.ply")
    roster = tmp_path / "roster.toml"
    roster.write_text('[materials.paint]\n[teams.red]\n[teams.blu]\n'
                      '[classes.fig]\nmesh = "fig.ply"\nlabels = "sidecar"\nmaterial = "paint"\n', encoding="utf-8")
    with pytest.raises(ValueError, match=r"classes\.fig\.sidecar: file not found: .*fig\.parts\.json$"):
        load_roster(roster)
    (tmp_path / "fig.parts.json").write_text(json.dumps({"ranges": [["chest", 0, 12]]}), encoding="utf-8")
    assert load_roster(roster).geometry("fig").part_names == ["chest"]
