"""The roster file: loading gives the structure written in the file; each wrong file a clear error."""
from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh

from assets import EXAMPLE, FLAWED, ROOT, TEAMS, box_glb, class_table, copy_example_roster, feet_and_chest, mini_roster, srgb_hex, write_roster
from readkit.analyzers.base import Threshold
from readkit.analyzers import all_analyzers
from readkit.inputs.environments import default_checks
from readkit.inputs.roster import load_roster

MINIMAL = mini_roster(views=("front", "side"), silhouette_sizes=(64, 32), height_px=96, spp=2, thumbnail_px=None,
                      thresholds="[thresholds.team_separation.delta_e]\ngood = 30\npoor = 10\n")


@pytest.fixture
def mini(tmp_path):
    return write_roster(tmp_path, MINIMAL)


# ------------------------------------------------------------------------------ structure


def test_minimal_roster_structure(mini):
    r = load_roster(mini)
    assert r.name == "mini"
    assert r.views == ["front", "side"]
    assert r.silhouette_sizes == [64, 32]
    assert (r.quality.height_px, r.quality.spp, r.quality.thumbnail_px) == (96, 2, 48)
    assert r.quality.colour_space == "cam16ucs"
    assert r.checks == default_checks(all_analyzers(), [])      # no environments: none of their checks
    assert r.team_names == ["red", "blu"]
    assert r.teams["red"].colour == pytest.approx(srgb_hex("#B8383B"), abs=1e-12)
    assert r.teams["blu"].materials["cloth"].albedo == pytest.approx(srgb_hex("#5885A2"), abs=1e-12)
    assert r.teams["blu"].materials["boots"].albedo == pytest.approx(srgb_hex("#202020"), abs=1e-12)
    assert r.thresholds == {"team_separation": {"delta_e": Threshold(30.0, 10.0)}}
    assert r.rig.ambient.colours == pytest.approx(np.tile(srgb_hex("#404040"), (6, 1)))
    spec = r.classes["box"]
    assert spec.mesh == mini.parent / "box.glb" and spec.mesh_ref == "box.glb"
    assert spec.parts_for("red") == {"feet": "boots"} and spec.default_material == "cloth"
    assert r.part_roles("box")["feet"] == ["feet"]


def test_material_defaults_are_where_every_material_starts(tmp_path):
    """[material_defaults] keys reach every library material and a team-only one; a material's own
    key (and a team's override) replaces the default's value."""
    text = MINIMAL.replace("[materials.cloth]", '[material_defaults]\nexponent = 17.0\nalbedo = "#FF0000"\n'
                                                 'rim_boost = 3.5\n[materials.cloth]')
    text = text.replace('[teams.blu.materials]\n', '[teams.blu.materials]\nbadge = { specular_mask = 0.25 }\n')
    r = load_roster(write_roster(tmp_path, text))
    red, blu = r.teams["red"].materials, r.teams["blu"].materials
    assert red["boots"].exponent == 17.0 and red["cloth"].exponent == 17.0
    assert red["boots"].rim_boost == 3.5
    assert red["boots"].albedo == pytest.approx(srgb_hex("#202020"), abs=1e-12)      # its own albedo wins
    assert red["cloth"].albedo == pytest.approx(srgb_hex("#B8383B"), abs=1e-12)      # the team's override wins
    assert blu["badge"].albedo == pytest.approx(srgb_hex("#FF0000"), abs=1e-12)      # team-only: from the defaults
    assert (blu["badge"].exponent, blu["badge"].specular_mask) == (17.0, 0.25)
    (tmp_path / "plain").mkdir()
    plain = load_roster(write_roster(tmp_path / "plain", MINIMAL)).teams["red"].materials["boots"]
    assert plain.exponent != 17.0 and plain.rim_boost != 3.5                         # without it: Material's own


def test_thresholds_merge_defaults_roster_class(tmp_path):
    text = MINIMAL + """
[classes.box.thresholds.team_separation.delta_e]
good = 40
poor = 20
[thresholds.value_gradient]
good = 5
poor = 1
"""
    r = load_roster(write_roster(tmp_path, text))
    defaults = {"delta_e": Threshold(25, 12), "delta_e_cvd": Threshold(12, 6)}
    assert r.thresholds_for(None, "team_separation", defaults) == {
        "delta_e": Threshold(30, 10), "delta_e_cvd": Threshold(12, 6)}
    assert r.thresholds_for("box", "team_separation", defaults)["delta_e"] == Threshold(40, 20)
    # a flat good/poor applies to an analyzer's single threshold whatever its key
    assert r.thresholds_for("box", "value_gradient", {"chest_minus_feet": Threshold(8, 0)}) == {
        "chest_minus_feet": Threshold(5, 1)}


def test_example_roster_structure(tmp_path):
    r = load_roster(copy_example_roster(EXAMPLE, tmp_path / "r"))   # generates the nine meshes into r/_build
    assert r.name == "tf2_example"
    assert r.class_names == ["scout", "soldier", "pyro", "demoman", "heavy", "engineer", "medic",
                             "sniper", "spy"]
    assert all((tmp_path / "r" / "_build" / f"{c}.glb").is_file() for c in r.class_names)
    assert r.views == ["front", "three_quarter", "side", "back"]
    assert r.silhouette_sizes == [256, 64, 32]
    assert [l.name for l in r.rig.lights] == ["key", "fill", "kicker"]
    red, blu = r.teams["red"], r.teams["blu"]
    assert red.colour_hex == "#B8383B" and blu.colour_hex == "#5885A2"
    assert red.materials["sleeves"].albedo == pytest.approx(srgb_hex("#B8383B"))
    # value design: shoes darker than trousers darker than the shirt, for both teams
    lum = lambda c: 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
    for team in (red, blu):
        m = team.materials
        assert lum(m["shoes"].albedo) < lum(m["trousers"].albedo) < lum(m["shirt"].albedo)
        assert m["shirt"].warp is not None and m["shirt"].rim and m["shirt"].model == "tf2"
    assert r.classes["medic"].roles["legs"] == ["legs", "coat"]
    assert r.thresholds_for("spy", "chest_contrast", {"chest_ratio": Threshold(1.15, 0.9)}) == {
        "chest_ratio": Threshold(0.75, 0.5)}


def test_flawed_roster_loads_with_its_flaws(tmp_path):
    r = load_roster(copy_example_roster(FLAWED, tmp_path / "r"))
    assert r.classes["spy"].mesh == r.classes["sniper"].mesh
    assert r.classes["scout"].poses["taunt"] == r.classes["sniper"].mesh          # a pose that collides
    assert r.classes["soldier"].loadouts["decoy"].name == "soldier_decoy.glb"    # a loadout that collides
    assert set(r.classes["soldier"].loadouts) == {"shotgun", "decoy"} and set(r.classes["demoman"].loadouts) == {"stickybomb"}
    assert r.classes["demoman"].materials["red"]["shirt"].model == "lambert"
    assert r.classes["demoman"].ambient.colours.max() == 0.0
    assert r.classes["medic"].materials["blu"]["shirt"].rim is False
    assert r.classes["pyro"].parts_for("blu")["chest"] == "red_shirt"


# ------------------------------------------------------------------------------ errors


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace('name = "mini"', 'name = "mini'), r"roster.toml: invalid TOML .*line 1"),
    (lambda t: "colour_sapce = 1\n" + t, r"roster.toml: colour_sapce: unknown key"),
    (lambda t: t.replace("spp = 2", "spp = 2\nfast = true"), r"roster.toml: quality.fast: unknown key"),
    (lambda t: t.replace('material = "cloth"\n', 'material = "cloth"\nmesh_scale = 2\n'),
     r"classes.box.mesh_scale: unknown key"),
    (lambda t: t.replace('mesh = "box.glb"', 'mesh = "nothere.glb"'),
     r"roster.toml: classes.box.mesh: file not found: .*nothere.glb"),
    (lambda t: t.replace("spp = 2", 'spp = "2"'), r"quality.spp: expected an integer, found '2'"),
    (lambda t: t.replace("spp = 2", "spp = 0"), r"quality.spp: expected a value >= 1, found 0"),
    (lambda t: t.replace("[64, 32]", "[64, 1]"), r"silhouette_sizes\[1\]: expected a value >= 2, found 1"),
    (lambda t: t.replace("poor = 10", "poor = 30"),
     r"thresholds.team_separation.delta_e: expected good != poor, found good = poor = 30"),
    (lambda t: t.replace("poor = 10", 'poor = "low"'),
     r"thresholds.team_separation.delta_e.poor: expected a number, found 'low'"),
    (lambda t: t.replace("[thresholds.team_separation.delta_e]", "[thresholds.team_spread.delta_e]"),
     r"thresholds.team_spread: unknown check id"),
    (lambda t: t.replace('views = ["front", "side"]', 'views = ["front", "top"]'),
     r"views\[1\]: expected one of .*found 'top'"),
    (lambda t: t.replace('views = ["front", "side"]', 'views = "front"'),
     r"views: expected a list of strings, found 'front'"),
    (lambda t: t.replace('name = "mini"', 'name = "mini"\nchecks = ["rim"]'),
     r"checks\[0\]: expected one of"),
    (lambda t: t.replace('parts = { feet = "boots" }', 'parts = { feet = "gold" }'),
     r"classes.box.parts.feet: no material 'gold'"),
    (lambda t: t.replace('albedo = "#202020"', 'albedo = "#2020"'),
     r"materials.boots.albedo: expected a colour"),
    (lambda t: t.replace("[materials.cloth]", "[material_defaults]\nexponant = 3\n[materials.cloth]"),
     r"roster.toml: material_defaults.exponant: unknown key"),
    (lambda t: t.replace("[materials.cloth]", "[material_defaults]\nexponent = -1\n[materials.cloth]"),
     r"roster.toml: material_defaults.exponent: "),
    (lambda t: t.replace('name = "mini"', 'name = "mini"\ngenerate = "os.path"'),
     r"generate: expected a module under readkit.examples."),
    (lambda t: t.replace("[classes.box]", "[classes.box.teams.green]\nparts = {}\n[classes.box]"),
     r"classes.box.teams.green: no such team"),
    (lambda t: t.replace('direction = [0.0, 0.0, 1.0]', 'direction = [0.0, 1.0]'),
     r"rig.lights\[0\].direction: expected a list of 3 numbers"),
])
def test_bad_roster_names_file_and_key(tmp_path, edit, message):
    path = write_roster(tmp_path, edit(MINIMAL))
    with pytest.raises(ValueError, match=message) as info:
        load_roster(path)
    text = str(info.value)
    assert text.startswith(str(path)) and "\n" not in text


def test_missing_file_and_missing_classes(tmp_path):
    with pytest.raises(ValueError, match="nope.toml: file not found"):
        load_roster(tmp_path / "nope.toml")
    with pytest.raises(ValueError, match=r"roster.toml: classes: missing"):
        load_roster(write_roster(tmp_path, MINIMAL.split("[classes.box]")[0]))


def test_generate_runs_when_a_mesh_is_missing(tmp_path):
    text = MINIMAL.replace('mesh = "box.glb"', 'mesh = "_build/heavy.glb"').replace(
        'name = "mini"', 'name = "mini"\ngenerate = "readkit.examples.tf2_characters"')
    r = load_roster(write_roster(tmp_path, text))
    assert (tmp_path / "_build" / "heavy.glb").is_file() and r.classes["box"].mesh.is_file()


# ------------------------------------------------------------------------------ scenes


def test_scene_materials_lights_camera(mini):
    r = load_roster(mini)
    scene = r.scene("box", "blu", "front", height_px=64, spp=1)
    g = scene.geometry
    assert sorted(g.part_names) == ["chest", "feet"]
    names = [m.name for m in scene.materials]
    for part, expected in (("feet", "boots"), ("chest", "cloth")):
        faces = g.face_part == g.part_names.index(part)
        assert faces.any() and {names[i] for i in g.face_material[faces]} == {expected}
    cloth = scene.materials[names.index("cloth")]
    assert cloth.albedo == pytest.approx(srgb_hex("#5885A2"))
    assert scene.camera.projection == "orthographic" and scene.camera.height == 64 and scene.camera.spp == 1
    assert scene.lights[0].direction == pytest.approx((0.0, 0.0, 1.0))
    # the geometry is loaded once and cached on the roster
    assert r.geometry("box") is r.geometry("box")
    # turntable: the key turns with the view: front (0,0,1) seen from the side is (1,0,0)
    side = r.scene("box", "red", "side", height_px=32, spp=1)
    assert side.lights[0].direction == pytest.approx((1.0, 0.0, 0.0), abs=1e-12)
    assert side.materials[[m.name for m in side.materials].index("cloth")].albedo == pytest.approx(srgb_hex("#B8383B"))


def test_scene_turntable_off_keeps_lights_fixed(tmp_path):
    r = load_roster(write_roster(tmp_path, MINIMAL.replace('[[rig.lights]]', 'turntable = false\n[[rig.lights]]')))
    d = r.scene("box", "red", "back", height_px=32, spp=1).lights[0].direction
    assert d == pytest.approx((0.0, 0.0, 1.0))


def test_scene_errors_name_class_team_view(mini):
    r = load_roster(mini)
    with pytest.raises(ValueError, match=r"classes.bob: no such class"):
        r.scene("bob", "red")
    with pytest.raises(ValueError, match=r"teams.green: no such team"):
        r.scene("box", "green")
    with pytest.raises(ValueError, match=r"views: unknown view 'top'"):
        r.scene("box", "red", "top")


def test_scene_part_not_in_mesh_is_named(tmp_path):
    r = load_roster(write_roster(tmp_path, MINIMAL.replace('parts = { feet = "boots" }', 'parts = { boots = "boots" }')))
    with pytest.raises(ValueError, match=r"classes.box.parts.boots: no such part in the mesh"):
        r.scene("box", "red")


def test_turn_is_a_rotation_about_up():
    from readkit.inputs.roster import _turn_light
    from reference_shading.scene import Light

    d = (-0.45, 0.75, 0.5)
    turned = _turn_light(Light(direction=d), 45.0).direction
    c = s = math.sqrt(0.5)
    assert turned == pytest.approx((c * d[0] + s * d[2], d[1], -s * d[0] + c * d[2]))
    assert np.linalg.norm(turned) == pytest.approx(np.linalg.norm(d))


# ------------------------------------------------------------------------------ artists' assets


def _box_obj_lines(centre, extents, vofs):
    b = trimesh.creation.box(extents=extents)
    b.apply_translation(centre)
    v = ["v %.5f %.5f %.5f" % tuple(p) for p in b.vertices]
    vt = ["vt %.4f %.4f" % ((p[0] + 1) / 2, (p[1] + 1) / 2) for p in b.vertices]
    f = ["f " + " ".join(f"{i + 1 + vofs}/{i + 1 + vofs}" for i in tri) for tri in b.faces]
    return v, vt, f


def obj_asset(dirpath: Path) -> Path:
    """An OBJ with an MTL and a texture: group 'feet' with material 'boots' (Kd), group 'chest' with
    material 'shirt' (map_Kd: a 4x4 sRGB (200, 40, 40) PNG)."""
    from PIL import Image

    v1, t1, f1 = _box_obj_lines((0, 0.1, 0), (0.4, 0.2, 0.4), 0)
    v2, t2, f2 = _box_obj_lines((0, 0.5, 0), (0.4, 0.6, 0.3), 8)
    Image.fromarray(np.full((4, 4, 3), [200, 40, 40], np.uint8)).save(dirpath / "cloth.png")
    (dirpath / "fig.mtl").write_text("newmtl boots\nKd 0.2 0.2 0.2\nnewmtl shirt\nKd 1 1 1\nmap_Kd cloth.png\n")
    (dirpath / "fig.obj").write_text("mtllib fig.mtl\n" + "\n".join(v1 + v2 + t1 + t2)
                                     + "\ng feet\nusemtl boots\n" + "\n".join(f1)
                                     + "\ng chest\nusemtl shirt\n" + "\n".join(f2) + "\n")
    return dirpath / "fig.obj"


def one_node_glb(path: Path, material_names=None) -> Path:
    """One GLB node holding both boxes (feet faces 0-11, chest faces 12-23); with material_names,
    two nodes named 'n0', 'n1' whose materials carry those names instead."""
    feet, chest = feet_and_chest()
    scene = trimesh.Scene()
    if material_names is None:
        scene.add_geometry(trimesh.util.concatenate([feet, chest]), node_name="figure", geom_name="figure")
    else:
        for i, (m, mat) in enumerate(zip((feet, chest), material_names)):
            m.visual = trimesh.visual.TextureVisuals(material=trimesh.visual.material.PBRMaterial(name=mat))
            scene.add_geometry(m, node_name=f"n{i}", geom_name=f"g{i}")
    path.write_bytes(scene.export(file_type="glb"))
    return path


def asset_roster(mesh, labels, feet, extra=""):
    """A roster of one class, "fig", from an artist's mesh: the part `feet` (named by `labels`) in
    "dark", the rest in "cloth"; `extra` goes at the end."""
    return f"""\
name = "assets"
[materials.cloth]
albedo = "#808080"
[materials.dark]
albedo = "#101010"
{TEAMS}{class_table("fig", mesh, labels, {feet: "dark"})}{extra}
"""


def _faces_of(scene, part):
    g = scene.geometry
    names = [m.name for m in scene.materials]
    faces = g.face_part == g.part_names.index(part)
    return {names[i] for i in g.face_material[faces]}, int(faces.sum())


@pytest.mark.parametrize("labels, feet, chest", [("node", "feet", "chest"), ("material", "boots", "shirt")])
def test_obj_with_mtl_through_the_roster(tmp_path, labels, feet, chest):
    obj_asset(tmp_path)
    path = tmp_path / "roster.toml"
    path.write_text(asset_roster(mesh="fig.obj", labels=labels, feet=feet, extra=""))
    scene = load_roster(path).scene("fig", "red", "front", height_px=32, spp=1)
    assert sorted(scene.geometry.part_names) == sorted([feet, chest])
    assert _faces_of(scene, feet) == ({"dark"}, 12)
    assert _faces_of(scene, chest) == ({"cloth"}, 12)


def test_obj_file_albedo_uses_the_mtl_texture(tmp_path):
    obj_asset(tmp_path)
    path = tmp_path / "roster.toml"
    path.write_text(asset_roster(mesh="fig.obj", labels="node", feet="feet", extra="file_albedo = true"))
    scene = load_roster(path).scene("fig", "blu", "front", height_px=32, spp=1)
    mats = {m.name: m for m in scene.materials}
    assert set(mats) == {"feet", "chest"}
    # Kd 0.2 is sRGB-decoded: ((0.2 + 0.055) / 1.055) ** 2.4
    assert mats["feet"].albedo == pytest.approx((((0.2 + 0.055) / 1.055) ** 2.4,) * 3, abs=1e-6)
    tex = mats["chest"].albedo_texture
    assert tex is not None and tex.shape[:2] == (4, 4)
    assert tex[0, 0, :3] == pytest.approx(srgb_hex("#C82828"), abs=2e-3)   # (200, 40, 40) decoded
    assert mats["chest"].model == "tf2"                                     # the rest from the roster


def test_glb_parts_by_material_name(tmp_path):
    one_node_glb(tmp_path / "fig.glb", material_names=["boots", "shirt"])
    path = tmp_path / "roster.toml"
    path.write_text(asset_roster(mesh="fig.glb", labels="material", feet="boots", extra=""))
    scene = load_roster(path).scene("fig", "blu", "side", height_px=32, spp=1)
    assert sorted(scene.geometry.part_names) == ["boots", "shirt"]
    assert _faces_of(scene, "boots") == ({"dark"}, 12) and _faces_of(scene, "shirt") == ({"cloth"}, 12)


def test_glb_parts_by_sidecar(tmp_path):
    import json

    one_node_glb(tmp_path / "fig.glb")
    (tmp_path / "fig.parts.json").write_text(json.dumps({"ranges": [["feet", 0, 12], ["chest", 12, 24]]}))
    path = tmp_path / "roster.toml"
    path.write_text(asset_roster(mesh="fig.glb", labels="sidecar", feet="feet",
                                        extra='sidecar = "fig.parts.json"'))
    r = load_roster(path)
    scene = r.scene("fig", "red", "front", height_px=32, spp=1)
    assert sorted(scene.geometry.part_names) == ["chest", "feet"]
    assert _faces_of(scene, "feet") == ({"dark"}, 12) and _faces_of(scene, "chest") == ({"cloth"}, 12)
    # the feet faces are the low ones: every feet vertex below y = 0.2
    g = scene.geometry
    feet_faces = g.faces[g.face_part == g.part_names.index("feet")]
    assert g.vertices[feet_faces][..., 1].max() <= 0.2 + 1e-6      # float32 in the GLB
    # without the sidecar key, <mesh>.parts.json next to the mesh is found
    path.write_text(asset_roster(mesh="fig.glb", labels="sidecar", feet="feet", extra=""))
    assert sorted(load_roster(path).scene("fig", "red").geometry.part_names) == ["chest", "feet"]


def test_team_mesh_and_missing_team_mesh(tmp_path):
    box_glb(tmp_path / "red.glb")
    box_glb(tmp_path / "blu.glb")
    path = tmp_path / "roster.toml"
    extra = '[classes.fig.teams.blu]\nmesh = "blu.glb"\n'
    path.write_text(asset_roster(mesh="red.glb", labels="node", feet="feet", extra=extra))
    r = load_roster(path)
    assert r.classes["fig"].mesh_for("blu") == tmp_path / "blu.glb"
    assert r.geometry("fig", "blu") is not r.geometry("fig", "red")
    path.write_text(asset_roster(mesh="red.glb", labels="node", feet="feet",
                                        extra=extra.replace("blu.glb", "gone.glb")))
    with pytest.raises(ValueError, match=r"classes.fig.teams.blu.mesh: file not found"):
        load_roster(path)


def test_corrupt_mesh_error_names_the_class(tmp_path):
    (tmp_path / "fig.glb").write_bytes(b"glTF garbage")
    path = tmp_path / "roster.toml"
    path.write_text(asset_roster(mesh="fig.glb", labels="node", feet="feet", extra=""))
    r = load_roster(path)                     # the file exists: reading it is deferred to the scene
    with pytest.raises(ValueError, match=r"roster.toml: classes.fig.mesh: .*fig.glb"):
        r.scene("fig", "red")


def test_documented_example_loads(tmp_path):
    """README.md's annotated roster example is a valid roster (the docs cannot drift)."""
    doc = (ROOT / "README.md").read_text()
    text = doc.split("## The roster file", 1)[1].split("```toml\n", 1)[1].split("```", 1)[0]
    (tmp_path / "meshes").mkdir()
    box_glb(tmp_path / "meshes" / "heavy.glb")
    path = tmp_path / "roster.toml"
    path.write_text(text.replace('generate = "readkit.examples.tf2_characters"', ""))
    r = load_roster(path)
    assert r.name == "my_roster" and r.class_names == ["heavy"]
    assert r.thresholds_for("heavy", "chest_contrast", {"chest_ratio": Threshold(1.15, 0.9)}) == {
        "chest_ratio": Threshold(1.3, 1.0)}
    assert r.thresholds_for("heavy", "value_gradient", {"chest_minus_feet": Threshold(8, 0)}) == {
        "chest_minus_feet": Threshold(8, 0)}
    assert r.teams["blu"].materials["shirt"].albedo == pytest.approx(srgb_hex("#88B0CC"))


def test_generated_meshes_from_an_older_builder_are_rebuilt(tmp_path):
    """A roster with `generate` refreshes meshes the builder made before when its stamp no longer
    matches (a changed builder), not only when a file is missing; files it did not stamp are left alone."""
    from readkit.examples import tf2_characters

    tmp_path = copy_example_roster(EXAMPLE, tmp_path / "r").parent
    build = tmp_path / "_build"
    tf2_characters.build_roster_meshes(build)
    fresh = (build / "scout.glb").read_bytes()
    (build / "scout.glb").write_bytes(b"made by an older builder")
    (build / tf2_characters.STAMP_NAME).write_text("older\n")
    load_roster(tmp_path / "roster.toml")
    assert (build / "scout.glb").read_bytes() == fresh

    own = tmp_path / "own"
    own.mkdir()
    for p in build.glob("*.glb"):
        (own / p.name).write_bytes(p.read_bytes())
    (own / "scout.glb").write_bytes(fresh[:-4] + b"    ")       # an artist's file: no stamp beside it
    (tmp_path / "roster.toml").write_text(EXAMPLE.read_text().replace('"_build/', '"own/'))
    load_roster(tmp_path / "roster.toml")
    assert (own / "scout.glb").read_bytes() == fresh[:-4] + b"    "
