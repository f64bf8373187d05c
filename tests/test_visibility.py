"""Visibility: hits, G-buffer attributes, threading, shadow rays and degenerate input.

Expected values come from geometry worked out by hand (a single triangle, an analytic sphere).
"""
import math

import numpy as np
import pytest
import trimesh

from reference_shading.camera import orbit_camera, primary_rays
from reference_shading.gbuffer import GBUFFER_KEYS
from reference_shading.meshio import geometry_from_trimesh
from reference_shading.scene import Geometry
from reference_shading.visibility import Visibility


def triangle_geometry(z=0.0):
    V = np.array([[0, 0, z], [1, 0, z], [0, 1, z]], float)
    N = np.array([[0, 0, 1], [1, 0, 1], [0, 1, 1]], float)        # deliberately not unit
    uv = np.array([[0, 0], [1, 0], [0, 1]], float)
    return Geometry(V, np.array([[0, 1, 2]]), N, uv, np.array([0]), ["chest"], np.array([0]), ["red"])


def test_single_triangle_known_answer():
    vis = Visibility(triangle_geometry(), threads=1)
    o = np.array([[0.25, 0.5, 1.0], [0.25, 0.5, -2.0], [2.0, 2.0, 1.0]], np.float32)
    d = np.array([[0, 0, -1], [0, 0, 1], [0, 0, -1]], np.float32)
    gb = vis.gbuffer(o, d)
    assert set(gb) == set(GBUFFER_KEYS)
    np.testing.assert_array_equal(gb["hit"], [True, True, False])
    np.testing.assert_allclose(gb["t"][:2], [1.0, 2.0], rtol=1e-6)
    assert gb["t"][2] == np.inf
    np.testing.assert_array_equal(gb["face_id"], [0, 0, -1])
    np.testing.assert_allclose(gb["position"][:2], [[0.25, 0.5, 0], [0.25, 0.5, 0]], atol=1e-7)
    np.testing.assert_array_equal(gb["position"][2], [0, 0, 0])
    # geometric normal faces the ray: +Z seen from above, -Z seen from below
    np.testing.assert_allclose(gb["geometric_normal"], [[0, 0, 1], [0, 0, -1], [0, 0, 0]], atol=1e-7)
    # interpolated: 0.25 * n0 + 0.25 * n1 + 0.5 * n2 = (0.25, 0.5, 1), normalized; not flipped
    n = np.array([0.25, 0.5, 1.0]) / math.sqrt(0.25 ** 2 + 0.5 ** 2 + 1)
    np.testing.assert_allclose(gb["normal"][:2], [n, n], atol=1e-6)
    np.testing.assert_allclose(gb["uv"], [[0.25, 0.5], [0.25, 0.5], [0, 0]], atol=1e-6)
    np.testing.assert_array_equal(gb["part"], [0, 0, -1])
    np.testing.assert_array_equal(gb["material"], [0, 0, -1])
    hits = vis.intersect(o, d)
    np.testing.assert_allclose(hits.u[:2], [0.25, 0.25], atol=1e-6)
    np.testing.assert_allclose(hits.v[:2], [0.5, 0.5], atol=1e-6)
    np.testing.assert_array_equal(hits.face, [0, 0, -1])


def test_gbuffer_computes_only_what_is_wanted():
    vis = Visibility(triangle_geometry(), threads=1)
    o = np.array([[0.25, 0.5, 1.0]], np.float32)
    d = np.array([[0, 0, -1]], np.float32)
    assert set(vis.gbuffer(o, d, want={"hit", "normal"})) == {"hit", "normal"}
    with pytest.raises(ValueError, match="unknown gbuffer keys"):
        vis.gbuffer(o, d, want={"albedo"})


def test_uv_absent_gives_zeros():
    g = triangle_geometry()
    g.uv = None
    gb = Visibility(g, threads=1).gbuffer(np.array([[0.25, 0.5, 1.0]]), np.array([[0, 0, -1.0]]), want={"uv"})
    np.testing.assert_array_equal(gb["uv"], [[0, 0]])


def sphere_geometry(subdiv=5, radius=1.0, centre=(0.0, 0.0, 0.0)):
    m = trimesh.creation.icosphere(subdivisions=subdiv, radius=radius)
    m.apply_translation(centre)
    return geometry_from_trimesh(m, part="ball", material="paint")


def test_sphere_hits_match_the_analytic_sphere():
    vis = Visibility(sphere_geometry(5))
    xs, ys = np.meshgrid(np.linspace(-0.9, 0.9, 13), np.linspace(-0.9, 0.9, 13))
    keep = xs ** 2 + ys ** 2 < 0.85
    x, y = xs[keep], ys[keep]
    o = np.stack([x, y, np.full_like(x, 5.0)], axis=1)
    d = np.tile([0.0, 0.0, -1.0], (len(x), 1))
    gb = vis.gbuffer(o, d)
    assert gb["hit"].all()
    z = np.sqrt(1 - x ** 2 - y ** 2)
    np.testing.assert_allclose(gb["t"], 5.0 - z, atol=1e-3)
    p = gb["position"]
    analytic = p / np.linalg.norm(p, axis=1, keepdims=True)          # (p - c) / r
    assert np.abs(gb["normal"] - analytic).max() < 1e-3
    np.testing.assert_allclose(np.linalg.norm(gb["normal"], axis=1), 1.0, atol=1e-6)
    assert np.all(np.sum(gb["geometric_normal"] * d, axis=1) < 0)
    assert set(np.unique(gb["part"])) == {0}


def test_threads_give_bit_identical_results():
    g = sphere_geometry(4)
    cam = orbit_camera(g.bounds, "three_quarter", pitch=15, height_px=96, spp=16)   # 147k rays > 2 chunks
    o, d = primary_rays(cam)
    ref = Visibility(g, threads=1).gbuffer(o, d)
    ref_compact = Visibility(g, threads=1).gbuffer(o, d, compact=True)
    assert np.array_equal(ref_compact["index"], np.flatnonzero(ref["hit"]))
    for threads in (2, 3):
        out = Visibility(g, threads=threads).gbuffer(o, d)
        for k in GBUFFER_KEYS:
            assert np.array_equal(ref[k], out[k]), k
        compact = Visibility(g, threads=threads).gbuffer(o, d, compact=True)   # per-chunk hits closed up in ray order
        for k in ("index",) + GBUFFER_KEYS:
            assert np.array_equal(ref_compact[k], compact[k]), k
    v1, v2 = Visibility(g, threads=1), Visibility(g, threads=2)
    h1, h2 = v1.intersect(o, d), v2.intersect(o, d)
    for k in ("hit", "t", "face", "u", "v"):
        assert np.array_equal(getattr(h1, k), getattr(h2, k)), k
    l = np.tile([0.3, 0.8, 0.5], (int(ref["hit"].sum()), 1))
    so = v1.shadow_origins(ref["position"][ref["hit"]], ref["geometric_normal"][ref["hit"]])
    assert np.array_equal(v1.occluded(so, l, np.inf), v2.occluded(so, l, np.inf))


def test_a_rays_gbuffer_does_not_depend_on_the_other_rays_of_the_call():
    """Every ray's entries are the same whether it comes first, in the middle of a chunk or at
    its end: nothing (OpenCV's vector body against its scalar tail included) depends on where a hit
    sits in the per-hit arrays."""
    g = sphere_geometry(3)
    o, d = primary_rays(orbit_camera(g.bounds, "three_quarter", height_px=40, spp=4))
    vis = Visibility(g, threads=1)
    full = vis.gbuffer(o, d)
    for start, stop in ((0, len(o)), (7, len(o)), (1, len(o) - 13), (len(o) // 3 + 5, len(o) // 3 + 2000)):
        part = vis.gbuffer(o[start:stop], d[start:stop])
        for k in GBUFFER_KEYS:
            assert np.array_equal(part[k], full[k][start:stop]), (k, start, stop)


@pytest.mark.parametrize("threads", [1, 2])
def test_compact_gbuffer_with_pieces_that_hit_nothing(threads):
    """Rays in several pieces where only the middle ones hit: empty pieces read as zero rows, the
    hits of the others land in ray order, and rays that all miss give empty per-hit arrays."""
    g = sphere_geometry(3)
    n = 200_000                                   # several pieces on two threads
    o = np.zeros((n, 3))
    o[:, 0] = np.linspace(-40.0, 40.0, n)         # |x| < 1 crosses the sphere: a band in the middle
    o[:, 2] = 5.0
    d = np.tile([0.0, 0.0, -1.0], (n, 1))
    vis = Visibility(g, threads=threads)
    gb = vis.gbuffer(o, d, compact=True)
    expected = np.flatnonzero(np.abs(o[:, 0]) < 1.0 - 1e-3)
    inside = np.flatnonzero(np.abs(o[:, 0]) < 1.0)
    assert set(expected) <= set(gb["index"]) <= set(inside)
    assert np.all(np.diff(gb["index"]) > 0) and np.array_equal(np.flatnonzero(gb["hit"]), gb["index"])
    for k in GBUFFER_KEYS:
        if k != "hit":
            assert len(gb[k]) == len(gb["index"]), k
    np.testing.assert_allclose(gb["position"][:, 0], o[gb["index"], 0], atol=1e-6)   # straight down the ray
    miss = vis.gbuffer(o + [0.0, 10.0, 0.0], d, compact=True)
    assert not miss["hit"].any() and len(miss["index"]) == 0
    assert miss["normal"].shape == (0, 3) and miss["uv"].shape == (0, 2) and miss["t"].shape == (0,)


def test_occluded_respects_tmax():
    vis = Visibility(sphere_geometry(3), threads=1)
    o = np.array([[0, 0, 5.0]] * 3)
    d = np.array([[0, 0, -1.0]] * 3)
    # the sphere's near surface is at distance 4 from z = 5
    np.testing.assert_array_equal(vis.occluded(o, d, np.array([3.5, 4.5, np.inf])), [False, True, True])
    np.testing.assert_array_equal(vis.occluded(o, -d, np.inf), [False] * 3)
    ro = np.broadcast_to(np.array([0, 0, 5.0], np.float32), (3, 3))           # read-only input is fine
    np.testing.assert_array_equal(vis.occluded(ro, d, 4.5), [True] * 3)


def test_shadow_eps_formula():
    vis = Visibility(sphere_geometry(2))                 # vertices reach |coordinate| = 1 exactly
    diag = float(np.linalg.norm(vis.geometry.bounds[1] - vis.geometry.bounds[0]))
    assert vis.shadow_eps == pytest.approx(1e-4 * diag + 8 * 2.0 ** -23, rel=1e-12)
    np.testing.assert_array_equal(vis.offset, [0, 0, 0])


LIGHTS = [(0, 0, 1), (1, 1, 1), (-1, 0.2, 0.3), (0, -1, 0), (0.3, 0.1, -1), (0.9, -0.4, 0.2)]


@pytest.mark.parametrize("scale,distance", [(1.0, 0.0), (1e-3, 0.0), (1e5, 0.0), (1.0, 1e5), (1e-3, 1e5)])
def test_no_shadow_acne_on_a_lit_convex_sphere(scale, distance):
    centre = np.array([distance, 0.5 * distance, -distance])
    g = sphere_geometry(4, radius=scale, centre=centre)
    vis = Visibility(g)
    if distance:
        np.testing.assert_allclose(vis.offset, centre, rtol=1e-12)
    cam = orbit_camera(g.bounds, "three_quarter", pitch=20, height_px=64)
    o, d = primary_rays(cam, dtype=np.float64)
    gb = vis.gbuffer(o, d)
    h = gb["hit"]
    assert h.sum() > 1000
    # hit positions lie on the (faceted) sphere, even 1e5 units out: float64 barycentric positions
    r = np.linalg.norm(gb["position"][h] - centre, axis=1) / scale
    assert np.all((r > 0.998) & (r < 1.0 + 1e-9))
    so = vis.shadow_origins(gb["position"][h], gb["geometric_normal"][h])
    for light in LIGHTS:
        l = np.asarray(light, float) / np.linalg.norm(light)
        occ = vis.occluded(so, np.tile(l, (len(so), 1)), np.inf)
        ndl = gb["normal"][h] @ l
        assert not np.any(occ & (ndl > 0.05)), f"acne for light {light}"
        assert np.all(occ[ndl < -0.05]), f"light leaks through the sphere for light {light}"


def test_degenerate_triangles_do_not_crash():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 2, 0], [2, 2, 0], [3, 3, 0], [5, 5, 0]], float)
    F = np.array([[0, 1, 2], [3, 4, 5], [3, 3, 3], [0, 3, 6]])     # good, collapsed, point, collinear
    N = np.zeros_like(V)                                              # zero-length normals everywhere
    N[1] = np.nan
    g = Geometry(V, F, N, None, np.zeros(4, int), ["p"], np.zeros(4, int), ["m"])
    vis = Visibility(g, threads=1)
    o = np.array([[0.2, 0.2, 1], [2, 2, 1], [2.5, 2.5, 1], [4, 4, 1]], float)
    d = np.tile([0, 0, -1.0], (4, 1))
    gb = vis.gbuffer(o, d)
    assert gb["hit"][0] and gb["face_id"][0] == 0
    for k in ("t", "position", "geometric_normal", "normal", "uv"):
        assert np.all(np.isfinite(gb[k][gb["hit"]])), k
    # zero/NaN vertex normals fall back to the geometric normal facing the ray
    np.testing.assert_allclose(gb["normal"][0], [0, 0, 1], atol=1e-7)
    np.testing.assert_allclose(np.linalg.norm(gb["normal"][gb["hit"]], axis=1), 1.0, atol=1e-6)


def test_bad_meshes_raise():
    g = triangle_geometry()
    g.vertices = g.vertices.copy()
    g.vertices[1, 2] = np.nan
    with pytest.raises(ValueError, match="vertices"):
        Visibility(g)
    g.vertices[1, 2] = np.inf
    with pytest.raises(ValueError, match="vertices"):
        Visibility(g)
    empty = Geometry(np.zeros((3, 3)), np.zeros((0, 3), int), np.zeros((3, 3)), None,
                     np.zeros(0, int), [], np.zeros(0, int), [])
    with pytest.raises(ValueError, match="mesh has no faces"):
        Visibility(empty)
    bad = triangle_geometry()
    bad.faces = np.array([[0, 1, 3]])
    with pytest.raises(ValueError, match="out of range"):
        Visibility(bad)


@pytest.mark.parametrize("hit_fraction", [0.8, 0.3])      # full-chunk path and hits-only path
def test_misses_are_zero_and_hits_exact_on_both_paths(hit_fraction):
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    g = Geometry(V, np.array([[0, 1, 2], [0, 2, 3]]), np.tile([0, 0, 2.0], (4, 1)), V[:, :2].copy(),
                 np.array([0, 1]), ["left", "right"], np.array([0, 0]), ["m"])
    n = 200
    k = int(hit_fraction * n)
    rng = np.random.default_rng(7)
    xy = np.concatenate([rng.uniform(0.01, 0.99, (k, 2)), rng.uniform(1.5, 3.0, (n - k, 2))])
    xy = xy[rng.permutation(n)]
    o = np.column_stack([xy, np.full(n, 2.0)])
    d = np.tile([0, 0, -1.0], (n, 1))
    gb = Visibility(g, threads=1).gbuffer(o, d)
    h = (xy[:, 0] < 1) & (xy[:, 1] < 1)
    np.testing.assert_array_equal(gb["hit"], h)
    np.testing.assert_allclose(gb["position"][h], np.column_stack([xy[h], np.zeros(h.sum())]), atol=1e-6)
    np.testing.assert_allclose(gb["uv"][h], xy[h], atol=1e-6)
    np.testing.assert_allclose(gb["normal"][h], np.tile([0, 0, 1.0], (h.sum(), 1)), atol=1e-7)
    np.testing.assert_allclose(gb["t"][h], 2.0, rtol=1e-6)
    # lower-right triangle (0,1,2) holds the points with y < x
    np.testing.assert_array_equal(gb["part"][h], np.where(xy[h, 1] < xy[h, 0], 0, 1))
    for key in ("position", "geometric_normal", "normal", "uv"):
        assert np.all(gb[key][~h] == 0), key
    assert np.all(gb["part"][~h] == -1) and np.all(gb["material"][~h] == -1)
    assert np.all(gb["face_id"][~h] == -1) and np.all(np.isinf(gb["t"][~h]))


def test_compact_gbuffer_is_the_dense_one_at_the_hits_and_local_origins_match_world_ones():
    """compact=True: per-hit arrays in ray order with their ray index; local=True: origins already
    re-centred (camera.primary_rays(origin=vis.offset)) give the same hits as world origins."""
    g = sphere_geometry(3)
    far = Geometry(g.vertices + 1e5, g.faces, g.vertex_normals, g.uv, g.face_part, g.part_names,
                   g.face_material, g.material_names)
    vis = Visibility(far, threads=2)
    assert np.any(vis.offset != 0)
    cam = orbit_camera(far.bounds, "three_quarter", height_px=48, spp=4)
    world_o, world_d = primary_rays(cam, dtype=np.float64)
    dense = vis.gbuffer(world_o, world_d)
    o, d = primary_rays(cam, origin=vis.offset)
    assert o.dtype == np.float32 and np.abs(o).max() < 10       # local: near the mesh centre
    compact = vis.gbuffer(o, d, local=True, compact=True)
    np.testing.assert_array_equal(compact["index"], np.flatnonzero(dense["hit"]))
    np.testing.assert_array_equal(compact["hit"], dense["hit"])
    for k in GBUFFER_KEYS:
        if k == "hit":
            continue
        a, b = dense[k][compact["index"]], compact[k]
        if k in ("face_id", "part", "material"):
            assert np.mean(a == b) > 0.99, k                    # float32 origin rounding may switch a face on an edge
        else:
            assert np.abs(np.asarray(a, float) - np.asarray(b, float)).max() < 1e-3, k
    assert compact["normal"].shape == (len(compact["index"]), 3)
    assert compact["normal"][:, 0].flags.c_contiguous           # column-major: each component contiguous
    np.testing.assert_allclose(compact["position"].mean(axis=0), far.vertices.mean(axis=0), atol=0.6)


def test_coverage_alone_uses_any_hit_and_agrees_with_closest_hit(monkeypatch):
    """want={"hit"} asks Embree's occlusion query (any hit): the same rays hit as with closest hit."""
    g = sphere_geometry(3)
    vis = Visibility(g, threads=2)
    cam = orbit_camera(g.bounds, "side", height_px=40, spp=4)
    o, d = primary_rays(cam)
    closest = vis.gbuffer(o, d, want={"hit", "face_id"}, compact=True)
    queries = []
    run = vis._scene.run

    class Spy:
        def run(self, *a, **k):
            queries.append(k.get("query", "INTERSECT"))
            return run(*a, **k)

    monkeypatch.setattr(vis, "_scene", Spy())
    alone = vis.gbuffer(o, d, want={"hit"}, compact=True)
    assert set(queries) == {"OCCLUDED"}
    np.testing.assert_array_equal(alone["hit"], closest["hit"])
    np.testing.assert_array_equal(alone["index"], closest["index"])
    assert 0.3 < closest["hit"].mean() < 0.9


_RECORD_KEYS = ("normal", "uv", "geometric_normal", "part", "material")


@pytest.mark.parametrize("combo", range(1, 1 << len(_RECORD_KEYS)))
def test_every_combination_of_per_face_record_keys_reads_the_right_columns(combo):
    """The per-face records hold only the wanted attributes, each at its own offset: every
    combination must give the values the transposed per-face tables give (computed here from the
    mesh itself), labels bit for bit even where their bits are a float NaN pattern."""
    want = {k for i, k in enumerate(_RECORD_KEYS) if combo >> i & 1}
    m = trimesh.creation.icosphere(subdivisions=2)
    nf = len(m.faces)
    uv = np.stack([m.vertices[:, 0], m.vertices[:, 1] * 0.5], axis=1)
    big = np.int32(0x7FC00001)                        # as float32 bits: a quiet NaN with a payload
    g = Geometry(m.vertices, m.faces, m.vertex_normals, uv, big - np.arange(nf, dtype=np.int32), ["p"],
                 np.arange(nf, dtype=np.int32) % 7, ["m"])
    vis = Visibility(g, threads=1)
    o, d = primary_rays(orbit_camera(g.bounds, "three_quarter", height_px=24))
    gb = vis.gbuffer(o, d, want=want | {"face_id"}, compact=True)
    hits = vis.intersect(o, d)
    f, u, v = gb["face_id"], hits.u[gb["index"]].astype(np.float64), hits.v[gb["index"]].astype(np.float64)
    assert len(f) > 100
    np.testing.assert_array_equal(hits.face[gb["index"]], f)     # both in the geometry's face order
    w = np.stack([1 - u - v, u, v], axis=1)[:, :, None]
    corners = lambda per_vertex: np.sum(w * per_vertex[m.faces[f]], axis=1)
    if "normal" in want:
        n = corners(m.vertex_normals)
        np.testing.assert_allclose(gb["normal"], n / np.linalg.norm(n, axis=1, keepdims=True), atol=2e-6)
    if "uv" in want:
        np.testing.assert_allclose(gb["uv"], corners(uv), atol=2e-6)
    if "geometric_normal" in want:                    # the face normal, turned towards the eye
        ng = m.face_normals[f] * -np.sign(np.sum(m.face_normals[f] * d[gb["index"]], axis=1))[:, None]
        np.testing.assert_allclose(gb["geometric_normal"], ng, atol=2e-6)
    if "part" in want:
        np.testing.assert_array_equal(gb["part"], big - f)
    if "material" in want:
        np.testing.assert_array_equal(gb["material"], f % 7)


@pytest.mark.parametrize("want, part_top, layout", [
    ({"normal", "uv", "part"}, (1 << 22) - 1, ("part", 9)),     # a full line: face id packed with the part
    ({"normal", "uv", "material"}, 1 << 22, ("material", 9)),   # or with the material
    ({"normal", "uv", "part"}, 1 << 22, "table"),               # a part label too large: the face-order table
    ({"normal", "part"}, 1 << 30, "column"),                    # a free column of the line
    ({"part"}, -1, "column"),
])
def test_face_ids_ride_in_the_record_only_where_they_cost_no_extra_line(want, part_top, layout):
    """320 faces need 9 bits, leaving 22 for a label (< 2**22) in one non-negative int32. Whatever the
    layout, face_id, part and material are the geometry's values of the face each ray hits."""
    m = trimesh.creation.icosphere(subdivisions=2)
    nf = len(m.faces)
    part = np.linspace(0, part_top, nf).astype(np.int32)[::-1].copy()     # the extremes included
    g = Geometry(m.vertices, m.faces, m.vertex_normals, m.vertices[:, :2], part, ["p"],
                 np.arange(nf, dtype=np.int32) % 5, ["m"])
    vis = Visibility(g, threads=1)
    stride, columns, packed = vis._face_tables.record(want | {"face_id"})
    assert stride == 16
    assert {"table": None, "column": None}.get(layout, layout) == packed
    assert ("face_id" in columns) == (layout == "column")
    o, d = primary_rays(orbit_camera(g.bounds, "three_quarter", height_px=24))
    gb = vis.gbuffer(o, d, want=want | {"face_id"}, compact=True)
    f = vis.intersect(o, d).face[gb["index"]]
    assert len(f) > 100 and len(np.unique(f)) > 50
    np.testing.assert_array_equal(gb["face_id"], f)
    if "part" in want:
        np.testing.assert_array_equal(gb["part"], part[f])
    if "material" in want:
        np.testing.assert_array_equal(gb["material"], f % 5)


def test_only_faces_with_near_unit_agreeing_corner_normals_skip_the_zero_length_guard():
    """Corner normals (1, 0, 0) and (1e-9, 0, 0) agree in direction, yet in float32 the edge n1 - n0
    rounds to -n0, so the interpolated normal reaches exactly zero at the short one's corner: such a
    face, like one with opposed corners, must keep the guard and the geometric-normal fallback.
    Unit corners within 90 degrees of each other cannot vanish: no face of a sphere is flagged."""
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    F = np.array([[0, 1, 2], [1, 3, 2], [0, 1, 3]])
    N = np.array([[1, 0, 0], [1e-9, 0, 0], [1, 0, 0], [-1, 0, 0]], float)
    g = Geometry(V, F, N, None, np.zeros(3, int), ["p"], np.zeros(3, int), ["m"])
    np.testing.assert_array_equal(Visibility(g, threads=1)._face_tables.risky_normals(), [True, True, True])
    N2 = np.array([[0, 0, 1], [0, 0.6, 0.8], [0.6, 0, 0.8], [0, 0, 2.5]], float)   # last: too long
    g2 = Geometry(V, F, N2, None, np.zeros(3, int), ["p"], np.zeros(3, int), ["m"])
    np.testing.assert_array_equal(Visibility(g2, threads=1)._face_tables.risky_normals(), [False, True, True])
    assert Visibility(sphere_geometry(2), threads=1)._face_tables.risky_normals() is None


def test_morton_order_of_the_cube_corners():
    """Z-order with x as the lowest bit: (0,0,0) (1,0,0) (0,1,0) (1,1,0) (0,0,1) ... whatever the
    input order; points in one cell keep their input order."""
    from reference_shading.raycast import _morton_order
    corners = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    shuffle = np.array([5, 2, 7, 0, 3, 6, 1, 4])
    order = _morton_order(corners[shuffle], np.zeros(3), np.ones(3))
    np.testing.assert_array_equal(shuffle[order], np.arange(8))
    same = np.array([[0.5, 0.5, 0.5]] * 3 + [[0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(_morton_order(same, np.zeros(3), np.ones(3)), [3, 0, 1, 2])


def test_interpolated_zero_normals_stay_zero_with_the_guard():
    """_interpolate(normalize=True) keeps a zero-length result at 0 (not NaN); only nonzero=True,
    for faces that cannot vanish, drops the guard."""
    from reference_shading.gbuffer import _interpolate
    tab = np.zeros((9, 2), np.float32)
    tab[0, 1] = 3.0                                   # face 1: base normal (3, 0, 0); face 0: all zero
    cols = [np.empty(2, np.float32) for _ in range(3)]
    u = v = np.array([0.25, 0.25], np.float32)
    _interpolate(tab, np.array([0, 1]), u, v, cols, normalize=True)
    np.testing.assert_array_equal(np.stack(cols, axis=1), [[0, 0, 0], [1, 0, 0]])
    with np.errstate(invalid="ignore", divide="ignore"):
        _interpolate(tab, np.array([0, 1]), u, v, cols, normalize=True, nonzero=True)
    assert np.isnan(cols[0][0]) and cols[0][1] == 1.0


@pytest.mark.parametrize("want", [{"geometric_normal"}, {"part", "t"}, {"uv"}, {"position", "material"}])
def test_any_subset_of_keys_equals_the_full_gbuffer(want):
    g = sphere_geometry(3)
    vis = Visibility(g, threads=2)
    o, d = primary_rays(orbit_camera(g.bounds, "front", height_px=32, spp=2))
    full = vis.gbuffer(o, d)
    part = vis.gbuffer(o, d, want=want)
    assert set(part) == want
    for k in want:
        np.testing.assert_array_equal(part[k], full[k])
