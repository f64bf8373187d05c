"""Hard cases for the reference shader (SHADING.md §5), through render():
grazing and back-facing views, zero-length normals, degenerate and zero-area triangles, meshes at
1e-3 and 1e5 scale and 1e5 units from the origin, exponents 1 and 150, one-texel and 4096-texel
ramps, a light exactly at a surface point, HDR light above 1. Output: finite, >= 0, coverage in
[0, 1]. Continuity: a light rotated by 0.1 degrees and a mesh moved by 1e-6 of its size move each
pixel by a bounded, tiny amount (bounds stated per test).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from assets import SCENE, png_bytes
from reference_shading.camera import orbit_camera
from reference_shading.plan import Needs
from reference_shading.primitives import primitive_geometry
from reference_shading.render import render
from reference_shading.scene import AmbientCube, Light, Material, Scene
from reference_shading.shading import model_names

H = 32
SPHERE = primitive_geometry("sphere", subdivisions=3)
ALL_AOVS = frozenset({"normal", "ndotl", "ndotv", "albedo", "shadow", "depth", "position", "uv"})


def moved(g, scale=1.0, offset=(0.0, 0.0, 0.0)):
    """The geometry scaled about the origin, then translated."""
    return dataclasses.replace(g, vertices=g.vertices * scale + np.asarray(offset, float))


def scene_of(geometry, material=Material(), lights=None, yaw=0.0, pitch=0.0, spp=1, height=H, ambient=0.05):
    lights = [Light(direction=(0.3, 0.5, 0.81), intensity=1.0)] if lights is None else lights
    cam = orbit_camera(geometry.bounds, view=yaw, pitch=pitch, projection="orthographic", height_px=height, spp=spp)
    return Scene(geometry=geometry, materials=[material], lights=lights,
                 ambient=AmbientCube.uniform((ambient, ambient, ambient)), camera=cam)


def assert_sane(r):
    """Finite, non-negative colour; coverage in [0, 1]; every AOV finite."""
    assert np.isfinite(r.linear).all() and (r.linear >= 0).all()
    assert ((r.coverage >= 0) & (r.coverage <= 1)).all()
    for name, a in r.aovs.items():
        a = np.asarray(a)
        if a.dtype.kind == "f":
            assert np.isfinite(a).all(), name


def unit(v):
    v = np.asarray(v, float)
    return tuple(v / np.linalg.norm(v))


directions = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).filter(lambda v: math.hypot(*v) > 1e-3).map(unit)


@settings(max_examples=30, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(model=st.sampled_from(model_names()), variant=st.sampled_from(["engine", "paper"]),
       exponent=st.one_of(st.just(1.0), st.just(150.0), st.floats(1.0, 150.0)),
       light=directions, yaw=st.floats(-180, 180), pitch=st.floats(-85, 85), shadows=st.booleans(),
       intensity=st.floats(0.0, 20.0))
def test_any_view_light_and_exponent_is_finite_and_non_negative(model, variant, exponent, light, yaw, pitch,
                                                                shadows, intensity):
    """Grazing, back-facing and back-lit views, exponents 1..150, HDR intensities up to 20."""
    m = Material(model=model, variant=variant, exponent=exponent, rim_exponent=exponent, phong_boost=2.0,
                 rim_boost=2.0)
    r = render(scene_of(SPHERE, m, [Light(direction=light, intensity=intensity, shadows=shadows)], yaw, pitch),
               Needs(shading=True, aovs=ALL_AOVS))
    assert_sane(r)
    # the orbit camera frames the bounding box, whose projection is at most sqrt(3) x the sphere's:
    # the sphere covers at least pi/4 / 3 / 1.2^2 ~ 18% of the frame (1.2: the framing margin)
    assert r.coverage.sum() > 0.15 * r.coverage.size


def test_hdr_light_goes_above_one_and_stays_finite():
    """Intensity 10 on albedo 0.8 Lambert: the brightest pixel is about 8 (n.l ~ 1 there), above 1."""
    m = Material(model="lambert", albedo=(0.8, 0.8, 0.8))
    r = render(scene_of(SPHERE, m, [Light(direction=(0, 0, 1), intensity=10.0, shadows=False)], ambient=0.0))
    assert_sane(r)
    assert 7.0 < r.linear.max() <= 8.0 + 1e-5
    assert r.srgb.max() == 255 and r.srgb.dtype == np.uint8


def _degenerate_sphere():
    """The sphere with every 7th vertex normal zeroed, plus zero-area faces: a collapsed triangle
    (one vertex three times), a needle (two vertices equal) and a sliver (three collinear)."""
    g = moved(SPHERE)
    n = g.vertex_normals.copy()
    n[::7] = 0.0
    V = np.vstack([g.vertices, [[0, 0, 1.2], [0.1, 0, 1.2], [0.2, 0, 1.2]]])
    N = np.vstack([n, np.zeros((3, 3))])
    k = len(g.vertices)
    F = np.vstack([g.faces, [[0, 0, 0], [1, 1, 2], [k, k + 1, k + 2]]])
    uv = None if g.uv is None else np.vstack([g.uv, np.zeros((3, 2))])
    return dataclasses.replace(g, vertices=V, vertex_normals=N, faces=F, uv=uv,
                               face_part=np.zeros(len(F), np.int32), face_material=np.zeros(len(F), np.int32))


@pytest.mark.parametrize("model", model_names())
def test_zero_length_normals_and_zero_area_triangles(model):
    g = _degenerate_sphere()
    r = render(scene_of(g, Material(model=model), pitch=20.0), Needs(shading=True, aovs=ALL_AOVS))
    assert_sane(r)
    n = r.aovs["normal"][r.coverage > 0]
    length = np.linalg.norm(n, axis=-1)
    assert (np.abs(length - 1) < 1e-3).all()      # the shading normal falls back to a unit vector


@pytest.mark.parametrize("scale, offset", [(1e-3, 0.0), (1e5, 0.0), (1.0, 1e5), (1e-3, 1e5)],
                         ids=["1e-3", "1e5", "1e5 from origin", "1e-3 at 1e5 from origin"])
def test_scale_and_distance_from_origin_change_nothing(scale, offset):
    """The orbit camera frames the bounds, so a scaled or far-away sphere renders as the unit one:
    the same coverage and shading within 1e-5 (primary rays are built in float64 and Visibility
    re-centres the mesh before Embree's float32: with float32 rays a 1e-3 sphere 1e5 from the origin
    covered the whole frame, and at 1e5 shading was off by 0.012). And no shadow acne: on a convex
    sphere, shadow rays on or off give the same picture where n.l > 0.05 (SHADING.md §5)."""
    m = Material(model="lambert", albedo=(0.7, 0.7, 0.7))
    light = unit((0.4, 0.6, 0.7))
    ref = render(scene_of(SPHERE, m, [Light(direction=light, shadows=False)]), Needs(shading=True, aovs={"ndotl"}))
    g = moved(SPHERE, scale, (offset, -offset, offset))
    lit = render(scene_of(g, m, [Light(direction=light, shadows=True)]), Needs(shading=True, aovs={"ndotl"}))
    assert_sane(lit)
    np.testing.assert_array_equal(ref.coverage, lit.coverage)
    inside = ref.coverage == 1
    assert np.abs(ref.linear - lit.linear)[inside].max() < 1e-5
    facing = inside & (ref.aovs["ndotl"][..., 0] > 0.05)
    assert facing.sum() > 100
    unshadowed = render(scene_of(g, m, [Light(direction=light, shadows=False)]))
    np.testing.assert_array_equal(lit.linear[facing], unshadowed.linear[facing])


@pytest.mark.parametrize("texels", [1, 2, 4096])
def test_warp_ramps_of_one_and_4096_texels(texels):
    """tf2 warp ramps: one texel is a constant diffuse warp (every lit pixel's diffuse the same
    colour); 4096 texels are a fine linear ramp. Output finite, >= 0; with the 1-texel ramp and
    no specular, rim or ambient, every covered pixel shows albedo x ramp colour x light."""
    ramp = np.linspace([0.0, 0.1, 0.2], [1.0, 0.9, 0.8], texels) if texels > 1 else np.array([[0.3, 0.5, 0.7]])
    m = Material(model="tf2", variant="paper", warp=ramp, albedo=(0.5, 0.5, 0.5), phong=False, rim=False)
    r = render(scene_of(SPHERE, m, [Light(direction=(0, 0, 1), shadows=False)], ambient=0.0))
    assert_sane(r)
    if texels == 1:
        covered = r.coverage == 1
        np.testing.assert_allclose(r.linear[covered], np.tile([0.15, 0.25, 0.35], (covered.sum(), 1)), atol=1e-5)


@pytest.mark.parametrize("model", model_names())
@pytest.mark.parametrize("shadows", [False, True])
def test_point_light_exactly_at_a_surface_point(model, shadows):
    """A point light on a vertex of the sphere (distance 0 there): finite, non-negative."""
    vertex = SPHERE.vertices[int(np.argmax(SPHERE.vertices[:, 2]))]
    light = Light(kind="point", position=tuple(vertex), attenuation=(0.0, 0.0, 1.0), intensity=1.0, shadows=shadows)
    r = render(scene_of(SPHERE, Material(model=model), [light], spp=4), Needs(shading=True, aovs=ALL_AOVS))
    assert_sane(r)


# ------------------------------------------------------------------------------ continuity

def _turn_about_y(d, degrees):
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    x, y, z = d
    return (c * x + s * z, y, -s * x + c * z)


@pytest.mark.parametrize("shadows", [False, True])
def test_light_turned_by_a_tenth_of_a_degree_lambert_bound(shadows):
    """Lambert: rgb = albedo * I * max(n.l, 0), and |n.l - n.l'| <= |l - l'| <= dtheta (radians),
    so every pixel moves by at most albedo * I * dtheta = 0.8 * 1 * 1.745e-3 (+1e-6 float32).
    With shadows on, a shadow flip happens only at the terminator, where n.l <= dtheta: same bound."""
    m = Material(model="lambert", albedo=(0.8, 0.8, 0.8))
    d = unit((0.5, 0.4, 0.75))
    a = render(scene_of(SPHERE, m, [Light(direction=d, shadows=shadows)], yaw=30.0, spp=4, height=48))
    b = render(scene_of(SPHERE, m, [Light(direction=_turn_about_y(d, 0.1), shadows=shadows)], yaw=30.0, spp=4,
                        height=48))
    bound = 0.8 * math.radians(0.1) + 1e-6
    diff = np.abs(a.linear - b.linear)
    assert diff.max() <= bound
    assert diff.max() > 0.1 * bound               # the light did move


@pytest.mark.parametrize("model", [m for m in model_names() if m != "lake"])
def test_light_turned_by_a_tenth_of_a_degree_every_model(model):
    """Every model (specular exponent 25, rims): every pixel within 0.02 (linear), the mean within
    1e-3. The bound: the steepest term is boost x (r.v)^k with k = 25, slope <= k, times
    dtheta = 1.745e-3 x 2 (the reflected vector turns twice as fast) ~ 0.09 in the worst pixel; we
    assert 0.02 which holds with margin for these settings and would catch a discontinuity
    (a clamp/branch jumping by a whole term is >= 0.05 here)."""
    m = Material(model=model, exponent=25.0, phong_boost=1.0, rim_boost=1.0)
    d = unit((0.5, 0.4, 0.75))
    a = render(scene_of(SPHERE, m, [Light(direction=d, shadows=False)], spp=4, height=48))
    b = render(scene_of(SPHERE, m, [Light(direction=_turn_about_y(d, 0.1), shadows=False)], spp=4, height=48))
    diff = np.abs(a.linear - b.linear)
    assert diff.max() <= 0.02 and diff.mean() <= 1e-3


def test_light_turned_by_a_tenth_of_a_degree_lake_bands():
    """Lake et al.'s hard-shaded toon bands are discontinuous by design: a 0.1 degree turn moves
    only the pixels on a band edge. Bound: at most 2% of covered pixels change by more than 1e-3,
    and the mean change is at most 2e-3."""
    m = Material(model="lake")
    d = unit((0.5, 0.4, 0.75))
    a = render(scene_of(SPHERE, m, [Light(direction=d, shadows=False)], spp=4, height=48))
    b = render(scene_of(SPHERE, m, [Light(direction=_turn_about_y(d, 0.1), shadows=False)], spp=4, height=48))
    diff = np.abs(a.linear - b.linear).max(axis=-1)
    covered = a.coverage > 0
    assert np.mean(diff[covered] > 1e-3) <= 0.02 and diff.mean() <= 2e-3


@pytest.mark.parametrize("model", ["lambert", "tf2"])
def test_mesh_moved_by_a_millionth_of_its_size(model):
    """Moving the mesh by 1e-6 of its size (the orbit camera follows the bounds): coverage changes
    in at most 1 of 4 samples of at most 2 pixels; covered pixels move by at most 1e-4 (linear)."""
    size = float(np.ptp(SPHERE.bounds, axis=0).max())
    m = Material(model=model)
    a = render(scene_of(SPHERE, m, spp=4, height=48))
    b = render(scene_of(moved(SPHERE, offset=(1e-6 * size, 0.0, 0.0)), m, spp=4, height=48))
    changed = a.coverage != b.coverage
    assert changed.sum() <= 2 and (np.abs(a.coverage - b.coverage) <= 0.25).all()
    same = ~changed & (a.coverage > 0)
    assert np.abs(a.linear - b.linear)[same].max() <= 1e-4


@pytest.mark.parametrize("width, bits", [(1, 8), (4096, 8), (1, 16), (4096, 16)])
def test_warp_ramp_image_files_of_one_and_4096_texels(tmp_path, width, bits):
    """A warp ramp given as a PNG (linear data, row 0 read left to right): 1 x 1 and 4096 x 1, 8 and
    16 bit grey. The scene loads, the ramp has `width` texels with the written values, the render is
    finite and non-negative; with the 1-texel ramp, every fully covered pixel is albedo x ramp."""
    from reference_shading.scene_io import load_scene

    top = 255 if bits == 8 else 65535
    values = np.linspace(0, top, width).round() if width > 1 else np.array([0.4 * top]).round()
    (tmp_path / "ramp.png").write_bytes(png_bytes(width, 1, bits, 0, values.reshape(1, width, 1)))
    text = SCENE.replace('albedo = "#808080"', 'albedo = [0.5, 0.5, 0.5]\nvariant = "paper"\nwarp = "ramp.png"\n'
                                                'phong = false\nrim = false')
    (tmp_path / "s.toml").write_text(text)
    scene, _ = load_scene(tmp_path / "s.toml")
    ramp = scene.materials[0].warp
    assert ramp.shape == (width, 3)
    np.testing.assert_allclose(ramp[:, 0], values / top, atol=1e-6)
    scene.ambient = AmbientCube()
    scene.lights = [Light(direction=(0, 0, 1), shadows=False)]
    r = render(scene)
    assert_sane(r)
    if width == 1:
        covered = r.coverage == 1
        np.testing.assert_allclose(r.linear[covered], 0.5 * values[0] / top, atol=1e-5)


@pytest.mark.parametrize("obj", ["v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n",
                                 "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"], ids=["point", "line", "one flat triangle"])
@pytest.mark.parametrize("view", [0.0, 90.0])
def test_meshes_of_zero_size_or_zero_area_render(tmp_path, obj, view):
    """A mesh collapsed to a point, to a line, or one triangle seen edge-on (view 90): the orbit
    camera still frames it and the render is finite; coverage is whatever is visible, >= 0."""
    from reference_shading.meshio import load_geometry

    (tmp_path / "m.obj").write_text(obj)
    g = load_geometry(tmp_path / "m.obj")
    r = render(scene_of(g, Material(model="tf2"), yaw=view), Needs(shading=True, aovs=ALL_AOVS))
    assert_sane(r)


@pytest.mark.parametrize("model", model_names())
def test_inverted_normals_face_away_from_the_eye(model):
    """Every shading normal flipped (n.v < 0 on every visible pixel, SHADING.md §5 first trap):
    the render is finite and non-negative, and the ndotv AOV really is negative."""
    g = dataclasses.replace(SPHERE, vertex_normals=-SPHERE.vertex_normals)
    r = render(scene_of(g, Material(model=model)), Needs(shading=True, aovs=ALL_AOVS))
    assert_sane(r)
    inside = r.coverage == 1
    assert (r.aovs["ndotv"][inside] < 0).mean() > 0.9


@pytest.mark.parametrize("channels", [0, 1, 2, 3, 4], ids=["HxW", "grey", "grey+alpha", "RGB", "RGBA"])
@pytest.mark.parametrize("key", ["albedo_texture", "specular_mask_texture", "exponent_texture"])
def test_textures_of_every_channel_count(key, channels):
    """A texture of any channel count (what read_image returns for grey, grey+alpha, RGB, RGBA PNGs,
    or a plain (H,W) array) renders finite; a uniform texture equals the constant it overrides:
    grey g as albedo -> albedo (g, g, g); mask m -> specular_mask m; exponent R -> 1 + 149 R."""
    g = 0.6
    shape = (3, 5) if channels == 0 else (3, 5, channels)
    tex = np.full(shape, g, np.float32)
    const = {"albedo_texture": {"albedo": (g, g, g)}, "specular_mask_texture": {"specular_mask": g},
             "exponent_texture": {"exponent": 1 + 149 * g}}[key]
    base = dict(model="tf2", rim_mask_amount=0.0)
    a = render(scene_of(SPHERE, Material(**base, **{key: tex})), Needs(shading=True, aovs=ALL_AOVS))
    b = render(scene_of(SPHERE, Material(**base, **const)))
    assert_sane(a)
    np.testing.assert_allclose(a.linear, b.linear, atol=1e-5)
