"""Tiled rendering (reference_shading.render.tiles): the tiles cover the image once, a tiled frame is
the untiled frame, and a frame's memory is bounded by the tile, not by the image."""
import dataclasses
import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reference_shading.camera import orbit_camera, primary_rays
from reference_shading.plan import Needs
from reference_shading.primitives import primitive_geometry
from reference_shading.render import TILE_SAMPLES, render, tiles
from reference_shading.scene import AmbientCube, Light, Material, Scene
from reference_shading.visibility import Visibility

ALL_AOVS = frozenset({"coverage", "mask", "depth", "position", "normal", "geometric_normal", "face_id", "part",
                      "material", "albedo", "ndotl", "ndotv", "shadow"})


@settings(max_examples=200, deadline=None)
@given(h=st.integers(1, 40), w=st.integers(1, 40), spp=st.integers(1, 20), budget=st.integers(1, 5000))
def test_tiles_cover_every_pixel_once_in_row_major_order_within_the_budget(h, w, spp, budget):
    seen = np.zeros((h, w), int)
    order = []
    for (r0, r1), (c0, c1) in tiles(h, w, spp, budget):
        assert 0 <= r0 < r1 <= h and 0 <= c0 < c1 <= w
        # at most `budget` samples, unless a single pixel is already more
        assert (r1 - r0) * (c1 - c0) * spp <= max(budget, spp)
        seen[r0:r1, c0:c1] += 1
        order.append(r0 * w + c0)
    assert np.all(seen == 1)
    assert order == sorted(order)


@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
def test_camera_rays_of_a_tile_are_the_image_rays_bit_for_bit(projection):
    cam = orbit_camera(np.array([[-1, 0, -1], [1, 2, 1.0]]), "three_quarter", projection=projection,
                       height_px=13, width_px=11, spp=3)
    origin = np.array([0.25, -3.0, 7.0])
    o, d = primary_rays(cam, origin=origin)
    o = o.reshape(13, 11, 3, 3)
    d = d.reshape(13, 11, 3, 3)
    to, td = primary_rays(cam, origin=origin, rows=(4, 9), cols=(2, 7))
    assert np.array_equal(to.reshape(5, 5, 3, 3), o[4:9, 2:7])
    assert np.array_equal(td.reshape(5, 5, 3, 3), d[4:9, 2:7])


@pytest.fixture(scope="module")
def figure():
    g = primitive_geometry("figure")
    # two materials (by height), so the per-material paths and the material AOV see both
    centres = g.vertices[g.faces].mean(axis=1)
    return dataclasses.replace(g, face_material=(centres[:, 1] > 1.0).astype(np.int32),
                               material_names=["low", "high"])


def _scene(geometry, projection, spp, height=48):
    mats = [Material(name="low", model="tf2", variant="engine", albedo=(0.6, 0.3, 0.2), exponent=12.0),
            Material(name="high", model="lambert", albedo=(0.2, 0.5, 0.7))]
    lights = [Light(direction=tuple(np.array([0.4, 0.6, 0.7]) / np.linalg.norm([0.4, 0.6, 0.7])), shadows=True,
                    name="key"),
              Light(kind="point", position=(-1.5, 2.5, 1.5), colour=(0.4, 0.5, 0.9), attenuation=(1.0, 0.1, 0.05),
                    shadows=True, name="fill")]
    cam = orbit_camera(geometry.bounds, "three_quarter", projection=projection, height_px=height, spp=spp)
    return Scene(geometry=geometry, materials=mats, lights=lights, ambient=AmbientCube.uniform((0.05, 0.05, 0.06)),
                 camera=cam, name="tiles")


@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
@pytest.mark.parametrize("spp,budget", [(4, 300), (4, 7), (1, 64), (9, 1)])
def test_a_tiled_frame_is_the_untiled_frame(figure, projection, spp, budget):
    """Bands of rows (budget 300, 64) and runs within a row (7, 1: one pixel a tile) give the same
    pixels and AOVs as one tile of the whole image. Every sample is shaded from its own G-buffer
    row, lights and shadow rays, and every pixel is the mean of its own samples, so nothing may
    differ, not even in the last bit."""
    scene = _scene(figure, projection, spp)
    vis = Visibility(figure, threads=2)
    needs = Needs(aovs=ALL_AOVS)
    whole = render(scene, needs, visibility=vis, tile_samples=10 ** 9)
    tiled = render(scene, needs, visibility=vis, tile_samples=budget)
    assert len(tiles(scene.camera.height, scene.camera.width, spp, budget)) > 1
    assert 0.1 < whole.coverage.mean() < 0.9
    assert np.array_equal(whole.linear, tiled.linear)
    assert set(whole.aovs) == set(tiled.aovs) == ALL_AOVS
    for name in ALL_AOVS:
        assert np.array_equal(whole.aovs[name], tiled.aovs[name]), name
    assert whole.aovs["shadow"].min() == 0 and whole.aovs["shadow"].max() == 1      # shadows were cast


def test_a_frame_of_a_default_tile_matches_the_single_tile_frame(figure):
    """The renderer's own tile size (several tiles at 1024 x 1024 x 1 spp would be needed for the
    budget to bite; this frame has 2) against one tile."""
    scene = _scene(figure, "orthographic", 16, height=200)
    assert scene.camera.height * scene.camera.width * 16 > TILE_SAMPLES
    vis = Visibility(figure)
    whole = render(scene, visibility=vis, tile_samples=10 ** 9)
    tiled = render(scene, visibility=vis)
    assert np.array_equal(whole.linear, tiled.linear)


def test_a_2048_frame_stays_under_512_mb_above_the_scene(figure):
    """Peak of the memory numpy allocates during a 2048 x 2048 render with shading, shadows of two
    lights and lighting AOVs (tracemalloc traces numpy's data buffers), over what was allocated
    before it (scene and Embree scene loaded). The untiled renderer took ~200 bytes a sample, ~0.8 GB
    here at 1 spp; the bound is a property of the tiling, so it holds at any resolution or spp."""
    scene = _scene(figure, "orthographic", 1, height=2048)
    scene = dataclasses.replace(scene, camera=dataclasses.replace(scene.camera, width=2048))
    vis = Visibility(figure, threads=1)
    needs = Needs(aovs=frozenset({"albedo", "ndotl", "part", "normal"}))
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        result = render(scene, needs, visibility=vis)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert result.coverage.mean() > 0.1
    # the outputs alone (linear RGB, coverage, albedo, ndotl x 2, part, normal, mask) are ~0.2 GB
    assert (peak - before) / 2 ** 20 < 512


def test_numpy_huge_page_advice_is_set_and_reported_and_the_environment_wins(monkeypatch):
    from reference_shading.memory import numpy_huge_pages

    monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE", raising=False)
    before = numpy_huge_pages(False)
    try:
        assert isinstance(before, bool)
        assert numpy_huge_pages(True) is False          # the previous setting comes back
        assert numpy_huge_pages(True) is True
        monkeypatch.setenv("NUMPY_MADVISE_HUGEPAGE", "1")
        assert numpy_huge_pages(False) is None          # the user's variable: nothing changed
        monkeypatch.delenv("NUMPY_MADVISE_HUGEPAGE")
        assert numpy_huge_pages(before) is True
    finally:
        numpy_huge_pages(before)


@settings(max_examples=100, deadline=None)
@given(counts=st.lists(st.integers(0, 5), min_size=1, max_size=30), channels=st.sampled_from([0, 1, 3]),
       dtype=st.sampled_from([np.float32, np.float64]), seed=st.integers(0, 2 ** 16))
def test_resolve_is_the_sequential_float64_mean_of_each_pixels_samples(counts, channels, dtype, seed):
    """Pixel k's value is (((s0 + s1) + s2) ...) / count in float64 over its samples in order,
    stored as float32; 0 where it has none. Written out per pixel here with Python floats."""
    from reference_shading.render import _pixel_runs, _resolve

    pix = np.repeat(np.arange(len(counts)), counts)
    rng = np.random.default_rng(seed)
    values = rng.normal(size=(len(pix),) + ((channels,) if channels else ())).astype(dtype)
    values = np.asfortranarray(values)
    got = _resolve(values, _pixel_runs(pix), 1, len(counts))[0]
    want = np.zeros((len(counts), channels or 1), np.float32)
    for k, c in enumerate(counts):
        rows = values[pix == k].reshape(c, channels or 1)
        for j in range(channels or 1):
            if c:
                acc = 0.0
                for x in rows[:, j]:
                    acc += float(x)
                want[k, j] = acc / c
    assert np.array_equal(got, want if channels else want[:, 0])
