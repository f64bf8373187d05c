"""The compiled per-hit reader (reference_shading/_gbuffer_kernel.c) against the numpy path: the same
bits for every key set, on meshes that take every branch (packed, free-column and table face ids,
risky normals with the zero-length guard and the geometric-normal fallback, no uv, a mesh far from
the origin), on one thread and two, over several casts.

Skipped where the kernel is not built (no C compiler at install), unless READKIT_REQUIRE_KERNEL=1
(as .ci/run sets it), where its absence is a failure.
"""
import itertools
import os

import numpy as np
import pytest
import trimesh

from reference_shading import kernel, raycast
from reference_shading.camera import orbit_camera, primary_rays
from reference_shading.gbuffer import GBUFFER_KEYS
from reference_shading.scene import Geometry
from reference_shading.visibility import Visibility


def test_the_kernel_is_built_where_ci_requires_it():
    if os.environ.get("READKIT_REQUIRE_KERNEL") != "1":
        pytest.skip("READKIT_REQUIRE_KERNEL is not set")
    assert kernel.LIB is not None, "reference_shading/_gbuffer_kernel was not built (pip install -e . with a C compiler)"


needs_kernel = pytest.mark.skipif(kernel.LIB is None, reason="the compiled kernel is not built")


def icosphere_geometry(part_top=3, centre=(0.0, 0.0, 0.0), uv=True):
    m = trimesh.creation.icosphere(subdivisions=3)
    m.apply_translation(centre)
    nf = len(m.faces)
    return Geometry(m.vertices, m.faces, m.vertex_normals, m.vertices[:, :2] * 0.5 if uv else None,
                    np.linspace(0, part_top, nf).astype(np.int32), ["p"], np.arange(nf, dtype=np.int32) % 5, ["m"])


def risky_geometry():
    """A height field with vanishing, opposed, tiny and NaN corner normals and degenerate faces."""
    xs = np.linspace(-1, 1, 9)
    V = np.array([[x, y, 0.2 * x * y] for y in xs for x in xs])
    F = []
    for j in range(8):
        for i in range(8):
            a = j * 9 + i
            F += [[a, a + 1, a + 10], [a, a + 10, a + 9]]
    F += [[0, 0, 0], [0, 1, 2]]                               # a point and a collinear sliver
    F = np.array(F)
    rng = np.random.default_rng(5)
    N = rng.normal(size=V.shape)                            # corner normals pointing every way
    N[::7] = 0.0
    N[V[:, 0] > 0.6] = 0.0                                  # faces with three zero corners: the fallback
    N[3] = np.nan
    N[5] *= 1e-9
    nf = len(F)
    return Geometry(V, F, N, rng.random((len(V), 2)), np.arange(nf) % 3, ["a", "b", "c"], np.zeros(nf, int), ["m"])


GEOMETRIES = {
    "packed": lambda: icosphere_geometry(),                       # 1280 faces: 11 bits, the part fits
    "face table": lambda: icosphere_geometry(part_top=1 << 21),  # too large to pack with the face id
    "far": lambda: icosphere_geometry(centre=(1e5, -2e5, 3e5)),
    "no uv": lambda: icosphere_geometry(uv=False),
    "risky": risky_geometry,
}
KEY_SETS = [set(c) for r in range(1, len(GBUFFER_KEYS) + 1) for c in itertools.combinations(GBUFFER_KEYS, r)]


def both_paths(monkeypatch, vis, o, d, want):
    fast = vis.gbuffer(o, d, want, compact=True)
    with monkeypatch.context() as m:
        m.setattr(kernel, "LIB", None)
        slow = vis.gbuffer(o, d, want, compact=True)
    return fast, slow


def assert_same_bits(fast, slow, label):
    assert set(fast) == set(slow), label
    for k in fast:
        a, b = np.ascontiguousarray(fast[k]), np.ascontiguousarray(slow[k])
        assert a.dtype == b.dtype and a.shape == b.shape, (label, k)
        assert a.tobytes() == b.tobytes(), (label, k, np.flatnonzero(a.reshape(len(a), -1) != b.reshape(len(b), -1))[:5])


@needs_kernel
@pytest.mark.parametrize("name", GEOMETRIES)
def test_every_key_set_gives_the_numpy_paths_bits(monkeypatch, name):
    g = GEOMETRIES[name]()
    vis = Visibility(g, threads=1)
    o, d = primary_rays(orbit_camera(g.bounds, "three_quarter", pitch=20, height_px=40, spp=2))
    fast, _ = both_paths(monkeypatch, vis, o, d, set(GBUFFER_KEYS))
    assert 500 < len(fast["index"]) < len(o)                     # hits and misses
    for want in KEY_SETS:
        assert_same_bits(*both_paths(monkeypatch, vis, o, d, want), (name, sorted(want)))


@needs_kernel
def test_the_risky_mesh_takes_the_guard_and_the_fallback(monkeypatch):
    """Not a vacuous comparison: some hits of the risky mesh get the geometric normal."""
    g = risky_geometry()
    vis = Visibility(g, threads=1)
    assert vis._face_tables.risky_normals() is not None
    o, d = primary_rays(orbit_camera(g.bounds, "front", pitch=30, height_px=48))
    fast, slow = both_paths(monkeypatch, vis, o, d, {"normal", "geometric_normal"})
    assert np.sum(np.all(fast["normal"] == fast["geometric_normal"], axis=1)) > 10
    assert_same_bits(fast, slow, "risky")


@needs_kernel
@pytest.mark.parametrize("threads", [1, 2])
def test_several_casts_on_one_and_two_threads(monkeypatch, threads):
    g = icosphere_geometry()
    vis = Visibility(g, threads=threads)
    o, d = primary_rays(orbit_camera(g.bounds, "side", height_px=200, spp=9))     # 360k rays: 3 casts
    assert len(o) > 2 * raycast.CAST
    for want in ({"t", "face_id", "normal", "uv", "part"}, set(GBUFFER_KEYS)):
        assert_same_bits(*both_paths(monkeypatch, vis, o, d, want), (threads, sorted(want)))


@needs_kernel
def test_unexpected_hit_arrays_are_refused_not_misread():
    """The kernel reads raw memory: an Embree output of another dtype (float64 t here) is an error."""
    g = icosphere_geometry()
    vis = Visibility(g, threads=1)
    scene = vis._scene

    class Float64Distances:
        def run(self, *args, **kwargs):
            r = scene.run(*args, **kwargs)
            r["tfar"] = r["tfar"].astype(np.float64)
            return r

    vis._scene = Float64Distances()
    o, d = primary_rays(orbit_camera(g.bounds, "front", height_px=16))
    with pytest.raises(TypeError, match="unexpected type or layout"):
        vis.gbuffer(o, d, {"t", "normal"}, compact=True)


@needs_kernel
def test_a_library_built_from_another_source_version_is_not_used(monkeypatch):
    """The ops are a C struct: a stale build (another ABI) would misread them, so it is refused with a
    warning and the numpy path runs."""
    monkeypatch.setattr(kernel, "ABI_VERSION", kernel.ABI_VERSION + 1)
    with pytest.warns(RuntimeWarning, match="another version"):
        assert kernel._load() is None
    monkeypatch.undo()
    assert kernel._load() is not None
