"""The nine example characters: labels, proportions, determinism, caching, no holes, distinct outlines."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest
import trimesh
from scipy import ndimage

from assets import EXAMPLE, nonempty
from readkit.examples import tf2_characters as tc
from reference_shading.camera import orbit_camera
from reference_shading.meshio import geometry_from_trimesh, merge_geometries
from reference_shading.plan import COVERAGE_ONLY
from reference_shading.render import render
from reference_shading.scene import AmbientCube, Material, Scene

VIEWS = ("front", "three_quarter", "side", "back")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("build")
    return tc.build_roster_meshes(out)


@pytest.fixture(scope="module")
def geometries():
    out = {}
    for c in tc.CLASSES:
        parts = tc.character_parts(c)
        out[c] = merge_geometries([geometry_from_trimesh(m, part=n, material=n) for n, m in parts.items()])
    return out


def test_builds_the_mesh_every_example_roster_class_names(built):
    """The example roster's `generate` relies on the builder: one file for each class, at the mesh
    path the roster gives it, in the roster's order."""
    classes = tomllib.loads(EXAMPLE.read_text(encoding="utf-8"))["classes"]
    assert list(tc.CLASSES) == list(classes)
    assert [f"_build/{p.name}" for p in built] == [c["mesh"] for c in classes.values()]
    assert all(p.is_file() and p.stat().st_size > 0 for p in built)


@pytest.mark.parametrize("cls", tc.CLASSES)
def test_glb_nodes_carry_part_labels(built, cls):
    scene = trimesh.load(built[tc.CLASSES.index(cls)], force="scene")
    nodes = set(scene.graph.nodes_geometry)
    assert {"feet", "legs", "waist", "chest", "arms", "hands", "head", "hat", "weapon"} <= nodes
    # the material of each part carries the part's name too (labels = "material" works as well)
    names = {g.visual.material.name for g in scene.geometry.values()}
    assert {"feet", "chest", "weapon"} <= names


@pytest.mark.parametrize("cls", tc.CLASSES)
def test_parts_closed_and_figure_placed(cls):
    parts = nonempty(tc.character_parts(cls), "parts")
    assert all(m.is_watertight for m in parts.values()), [n for n, m in parts.items() if not m.is_watertight]
    allv = np.concatenate([m.vertices for m in parts.values()])
    top = allv[:, 1].max()
    assert allv[:, 1].min() == pytest.approx(0.0, abs=1e-9)           # feet on the ground
    assert 1.7 <= top <= 2.1                                           # about 1.8-2.0 tall
    feet = parts["feet"].vertices
    assert abs(feet[:, 0].mean()) < 1e-9                               # centred on x = 0
    assert abs(parts["legs"].vertices[:, 2].mean()) < 1e-9             # legs on z = 0
    assert parts["feet"].vertices[:, 2].max() > 0.15                  # toes point +Z (facing +Z)
    # weapon held at chest height: it touches the hands, and the hands are in the chest's height range
    chest = parts["chest"].vertices[:, 1]
    hands = parts["hands"].vertices
    assert chest.min() <= hands[:, 1].mean() <= chest.max()
    grip = hands.mean(axis=0)                                          # between the two hands
    inside = parts["weapon"].contains([grip])[0]
    gap = float(np.linalg.norm(parts["weapon"].vertices - grip, axis=1).min())
    assert inside or gap < 0.12, f"weapon {gap:.3f} from the hands"



def coplanar_overlaps(vertices, faces) -> int:
    """How many ordered face pairs (a, b) lie in one plane, face the same way and overlap: a point
    inside a (its centroid, or halfway from it to a corner) is strictly inside b. Such faces tie
    for every ray that meets them, so which one a ray hits (its part label, its normal) is up to
    the BVH's traversal order, not the model."""
    tri = np.asarray(vertices, float)[np.asarray(faces)]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    plane = np.round(np.c_[n, np.einsum("ij,ij->i", n, tri[:, 0])] * 1e4).astype(np.int64)
    _, group = np.unique(plane, axis=0, return_inverse=True)
    c = tri.mean(axis=1)
    points = np.stack([c] + [(c + tri[:, k]) / 2 for k in range(3)], axis=1)      # (F, 4, 3)
    count = 0
    for g in np.unique(group.ravel()):
        members = np.flatnonzero(group.ravel() == g)
        for b in members if len(members) > 1 else ():
            a0, e0, e1 = tri[b, 0], tri[b, 1] - tri[b, 0], tri[b, 2] - tri[b, 0]
            p = points[members[members != b]] - a0                                    # (M, 4, 3)
            d00, d01, d11 = e0 @ e0, e0 @ e1, e1 @ e1
            d20, d21 = p @ e0, p @ e1
            den = d00 * d11 - d01 * d01
            v = (d11 * d20 - d01 * d21) / den
            w = (d00 * d21 - d01 * d20) / den
            inside = (v > 1e-4) & (w > 1e-4) & (1 - v - w > 1e-4)
            count += int(inside.any(axis=1).sum())
    return count


def test_the_coplanar_face_check_finds_two_caps_in_one_plane():
    tube = trimesh.creation.cylinder(radius=0.05, segment=[(0, 0, 0), (0, 0, 1)], sections=12)
    ring = trimesh.creation.cylinder(radius=0.08, segment=[(0, 0, 0.8), (0, 0, 1)], sections=12)
    both = trimesh.util.concatenate([tube, ring])
    assert coplanar_overlaps(both.vertices, both.faces) > 0
    ring = trimesh.creation.cylinder(radius=0.08, segment=[(0, 0, 0.8), (0, 0, 1.01)], sections=12)
    apart = trimesh.util.concatenate([tube, ring])
    assert coplanar_overlaps(apart.vertices, apart.faces) == 0


@pytest.mark.parametrize("cls", tc.CLASSES)
def test_no_two_faces_of_a_class_tie_for_a_ray(cls):
    """No coincident faces in any example class, pose or loadout (they made the soldier's and the
    engineer's weapon hits depend on Embree's tie-breaking)."""
    variants = [tc.character_parts(cls)] + [tc.character_parts(cls, pose) for pose in tc.CLASS_POSES.get(cls, ())]
    for loadout in tc.CLASS_LOADOUTS.get(cls, {}):
        variants.append({**tc.character_parts(cls), "weapon": tc.loadout_parts(cls, loadout)["weapon"]})
    for parts in variants:
        whole = trimesh.util.concatenate(list(parts.values()))
        assert coplanar_overlaps(whole.vertices, whole.faces) == 0

def test_class_features():
    width = lambda c, part: np.ptp(tc.character_parts(c)[part].vertices[:, 0])
    # heavy is the broadest figure, spy and scout the slimmest
    chest = {c: width(c, "chest") for c in tc.CLASSES}
    assert max(chest, key=chest.get) == "heavy" and chest["heavy"] > 1.5 * chest["spy"]
    assert min(chest["spy"], chest["scout"]) == min(chest.values())
    # the sniper's hat brim is the widest hat; the sniper's rifle the longest weapon
    hats = {c: width(c, "hat") for c in tc.CLASSES}
    assert max(hats, key=hats.get) == "sniper"
    def length(c):                      # the weapon's diameter: largest distance between two vertices
        v = tc.character_parts(c)["weapon"].convex_hull.vertices
        return float(np.sqrt(((v[:, None, :] - v[None, :, :]) ** 2).sum(-1)).max())
    length = {c: length(c) for c in tc.CLASSES}
    assert length["sniper"] > 1.4 and sorted(length, key=length.get)[-2:] == ["heavy", "sniper"]
    assert min(length, key=length.get) == "spy"                       # a knife
    assert {"coat"} <= set(tc.character_parts("medic")) and {"tank"} <= set(tc.character_parts("pyro"))


def test_build_is_deterministic_and_cached(tmp_path):
    a = tc.build_roster_meshes(tmp_path / "a")
    b = tc.build_roster_meshes(tmp_path / "b")
    assert [p.read_bytes() for p in a] == [p.read_bytes() for p in b]
    stamp = (tmp_path / "a" / tc.STAMP_NAME).read_text()
    mtimes = [p.stat().st_mtime_ns for p in a]
    again = tc.build_roster_meshes(tmp_path / "a")                  # cached: nothing rewritten
    assert [p.stat().st_mtime_ns for p in again] == mtimes
    a[0].unlink()                                                     # a missing file triggers a build
    tc.build_roster_meshes(tmp_path / "a")
    assert a[0].read_bytes() == b[0].read_bytes()
    assert (tmp_path / "a" / tc.STAMP_NAME).read_text() == stamp


def test_unknown_class_is_an_error():
    with pytest.raises(ValueError, match="class 'pyromancer'"):
        tc.character_parts("pyromancer")


def _mask(geometry, view, height):
    cam = orbit_camera(geometry.bounds, view=view, projection="orthographic", height_px=height, spp=1)
    scene = Scene(geometry, [Material()] * len(geometry.material_names), [], AmbientCube(), cam)
    return render(scene, COVERAGE_ONLY).mask


@pytest.mark.parametrize("cls", tc.CLASSES)
def test_no_holes_from_any_view_at_128px(geometries, cls):
    for view in VIEWS:
        m = _mask(geometries[cls], view, 128)
        assert m.sum() > 500
        holes = ndimage.binary_fill_holes(m) & ~m
        assert not holes.any(), f"{cls} {view}: {int(holes.sum())} hole pixels"
        # one connected figure (weapons and accessories touch the body)
        assert ndimage.label(m, np.ones((3, 3)))[1] == 1, f"{cls} {view}: detached parts"


def test_silhouettes_distinct_at_32px(geometries):
    from readkit.analyzers.silhouette import METRICS, silhouette_distance

    good = METRICS["margin"].threshold.good          # the check's pass line for the nearest class
    for view in VIEWS:
        masks = {c: _mask(geometries[c], view, 32) for c in tc.CLASSES}
        for i, a in enumerate(tc.CLASSES):
            for b in tc.CLASSES[i + 1:]:
                d = silhouette_distance(masks[a], masks[b])
                assert d > good, f"{view}: {a} vs {b} only {d:.3f} apart (passes from {good})"
