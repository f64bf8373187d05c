"""Per-term functions of the shading models against hand-computed values (SHADING.md sections 1-5)."""
import math

import numpy as np
import pytest

from reference_shading.shading import get_model, MODELS
from reference_shading.shading.ambient import ambient_cube
from reference_shading.shading.ramps import ramp_from_stops, ramp_lookup, sample_texture, texture2d_lookup
from reference_shading.shading import terms as T

# Six distinct faces, order +X, -X, +Y, -Y, +Z, -Z.
CUBE = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0],
                 [1.0, 1.0, 0.0], [0.0, 1.0, 1.0], [1.0, 0.0, 1.0]])


# ---------------------------------------------------------------- ambient cube (section 3)

@pytest.mark.parametrize("axis_dir, face", [((1, 0, 0), 0), ((-1, 0, 0), 1), ((0, 1, 0), 2),
                                             ((0, -1, 0), 3), ((0, 0, 1), 4), ((0, 0, -1), 5)])
def test_ambient_cube_axis_normals_return_their_face_exactly(axis_dir, face):
    out = ambient_cube(np.array([axis_dir], float), CUBE)
    assert np.array_equal(out[0], CUBE[face])


def test_ambient_cube_diagonal_is_mean_of_three_faces():
    x = np.array([[1.0, 1.0, 1.0]]) / math.sqrt(3.0)
    # +X (1,0,0), +Y (0,0,1), +Z (0,1,1) each weighted 1/3 -> (1/3, 1/3, 2/3)
    np.testing.assert_allclose(ambient_cube(x, CUBE)[0], [1 / 3, 1 / 3, 2 / 3], atol=1e-12)
    x = np.array([[-1.0, -1.0, -1.0]]) / math.sqrt(3.0)
    # -X (0,1,0), -Y (1,1,0), -Z (1,0,1) -> (2/3, 2/3, 1/3)
    np.testing.assert_allclose(ambient_cube(x, CUBE)[0], [2 / 3, 2 / 3, 1 / 3], atol=1e-12)


def test_ambient_cube_keeps_float32_and_rejects_bad_shapes():
    out = ambient_cube(np.array([[0, 0, 1]], np.float32), CUBE)
    assert out.dtype == np.float32
    with pytest.raises(ValueError, match="ambient cube colours"):
        ambient_cube(np.array([[0, 0, 1.0]]), np.zeros((5, 3)))
    with pytest.raises(ValueError, match="ambient_cube x"):
        ambient_cube(np.zeros((3,)), CUBE)


# ---------------------------------------------------------------- half-Lambert, warp (sections 1-2)

def test_half_lambert_at_minus_one_zero_one():
    np.testing.assert_allclose(T.half_lambert(np.array([-1.0, 0.0, 1.0])), [0.0, 0.5, 1.0])
    # squared (engine without a ramp, classic Valve half Lambert): 0, 0.25, 1
    h = T.half_lambert(np.array([-1.0, 0.0, 1.0]))
    np.testing.assert_allclose(h * h, [0.0, 0.25, 1.0])


def test_warp_lookup_at_zero_half_one_and_engine_doubling():
    ramp = np.array([[0.0, 0.0, 0.0], [0.25, 0.5, 0.75], [1.0, 1.0, 1.0]])
    h = T.half_lambert(np.array([-1.0, 0.0, 1.0]))
    out = ramp_lookup(ramp, h)
    np.testing.assert_allclose(out, [[0, 0, 0], [0.25, 0.5, 0.75], [1, 1, 1]])
    tf2 = get_model("tf2")
    n = np.array([[0.0, 0.0, 1.0]] * 3)
    ls = [(np.array([[0, 0, -1.0], [1, 0, 0.0], [0, 0, 1.0]]), np.ones((3, 3)))]
    geometry = tf2.light_geometry(n, n, ls, np.ones(3), reflection=False)
    # engine w = 2 ramp(h): 0, (0.5, 1, 1.5), 2
    np.testing.assert_allclose(tf2.diffuse_engine(geometry, ramp), [[0, 0, 0], [0.5, 1.0, 1.5], [2, 2, 2]])
    # no ramp: h^2
    np.testing.assert_allclose(tf2.diffuse_engine(geometry, None), [[0] * 3, [0.25] * 3, [1] * 3])


def test_ramp_lookup_samples_texel_centres_like_a_gpu():
    """A ramp table is a 1-D texture as tex1D reads it: texel i centred at (i + 0.5)/M, clamp to
    edge, linear filter between the two nearest centres (nearest: the texel containing t)."""
    ramp = np.array([[0.0], [10.0], [20.0], [30.0]])      # centres at 1/8, 3/8, 5/8, 7/8
    t = np.array([0.125, 0.25, 0.5, 0.875, 0.0, 0.1, 0.95, 1.0, -0.5, 1.5, np.nan])
    # 1/4 is halfway between the first two centres; below 1/8 and above 7/8 the edge texel holds
    np.testing.assert_allclose(ramp_lookup(ramp, t)[:, 0], [0, 5, 15, 30, 0, 0, 30, 30, 0, 30, 0], atol=1e-12)
    # nearest: texel floor(4 t), so the edges sit at 1/4, 1/2, 3/4 (ties go up)
    near = ramp_lookup(ramp, np.array([0.24, 0.26, 0.5, 0.74, 0.99, 1.0]), "nearest")[:, 0]
    np.testing.assert_allclose(near, [0, 10, 20, 20, 30, 30])
    one = np.array([[0.3, 0.6, 0.9]])
    np.testing.assert_allclose(ramp_lookup(one, np.array([0.0, 0.5, 1.0])), np.tile(one, (3, 1)))
    assert ramp_lookup(ramp, np.array([0.5], np.float32)).dtype == np.float32
    with pytest.raises(ValueError, match="ramp filter"):
        ramp_lookup(ramp, t, "cubic")
    with pytest.raises(ValueError, match="ramp"):
        ramp_lookup(np.zeros((0, 3)), t)


@pytest.mark.parametrize("m", [256, 32])
def test_ramp_image_of_its_own_texel_centres_reads_back_the_identity(m):
    """An image ramp whose texel i holds (i + 0.5)/M (what a linear 0..1 ramp exported at M texels
    holds) gives back t between the first and last centres, and the edge texel beyond them.
    Addressed at the ends (index t (M - 1)) this was off by up to 0.5/(M - 1): 2.0e-3 at 256, 1.6e-2 at 32."""
    ramp = np.repeat(((np.arange(m) + 0.5) / m)[:, None], 3, axis=1)
    t = np.linspace(0.0, 1.0, 4097)
    want = np.clip(t, 0.5 / m, 1 - 0.5 / m)
    np.testing.assert_allclose(ramp_lookup(ramp, t), np.repeat(want[:, None], 3, axis=1), rtol=0, atol=1e-12)
    t32 = t.astype(np.float32)
    np.testing.assert_allclose(ramp_lookup(ramp.astype(np.float32), t32)[:, 0], np.clip(t32, 0.5 / m, 1 - 0.5 / m),
                               rtol=0, atol=1e-6)


def test_colour_stops_are_evaluated_exactly_between_the_stops():
    stops = [(1.0, (1.0, 1.0, 1.0)), (0.0, (0.0, 0.0, 0.0)), (0.3, (0.6, 0.3, 0.0))]   # unsorted on purpose
    ramp = ramp_from_stops(stops)
    t = np.array([0.0, 0.1, 0.3, 0.65, 1.0, -1.0, 2.0, np.nan])
    # piecewise linear at t itself: 0.1 is a third of the way to the 0.3 stop; 0.65 halfway from 0.3 to 1
    want = [[0, 0, 0], [0.2, 0.1, 0.0], [0.6, 0.3, 0.0], [0.8, 0.65, 0.5], [1, 1, 1], [0, 0, 0], [1, 1, 1], [0, 0, 0]]
    np.testing.assert_allclose(ramp_lookup(ramp, t), want, rtol=0, atol=1e-15)
    assert ramp_lookup(ramp, t.astype(np.float32)).dtype == np.float32
    # outside the first and last stop the colour holds; one stop is a constant
    inner = ramp_from_stops([(0.25, (0.2, 0.4, 0.6)), (0.75, (0.4, 0.4, 0.4))])
    np.testing.assert_allclose(ramp_lookup(inner, np.array([0.0, 0.5, 1.0])),
                               [[0.2, 0.4, 0.6], [0.3, 0.4, 0.5], [0.4, 0.4, 0.4]], rtol=0, atol=1e-15)
    single = ramp_from_stops([(0.5, (0.2, 0.4, 0.6))])
    np.testing.assert_allclose(ramp_lookup(single, np.array([0.0, 0.7])), np.tile([0.2, 0.4, 0.6], (2, 1)))
    # two stops at one position are a hard edge; the later one holds from that position on
    hard = ramp_from_stops([(0.0, (0, 0, 0)), (0.5, (0, 0, 0)), (0.5, (1, 1, 1)), (1.0, (1, 1, 1))])
    np.testing.assert_allclose(ramp_lookup(hard, np.array([0.4999, 0.5, 0.5001]))[:, 1], [0, 1, 1])
    with pytest.raises(ValueError, match="ramp stop 0"):
        ramp_from_stops([(1.5, (0, 0, 0))])
    with pytest.raises(ValueError, match="expected 1 to 256"):
        ramp_from_stops([])


def test_colour_stops_from_a_scene_file_reach_the_engine_diffuse_exactly(tmp_path):
    """warp = [[pos, colour], ...] in a material: the engine's w = 2 ramp(h) at h itself."""
    from reference_shading.scene_io import material_from_dict

    m = material_from_dict({"warp": [[0.0, [0.0, 0.0, 0.0]], [0.3, [0.6, 0.3, 0.0]], [1.0, [1.0, 1.0, 1.0]]]},
                           "s.toml: materials.skin", tmp_path, "skin")
    tf2 = get_model("tf2")
    ndotl = np.array([-0.4, -0.8, 0.3])                 # h = 0.3, 0.1, 0.65
    n = np.array([[0.0, 0.0, 1.0]] * 3)
    ls = [(np.stack([np.sqrt(1 - ndotl ** 2), np.zeros(3), ndotl], axis=1), np.ones((3, 3)))]
    geometry = tf2.light_geometry(n, n, ls, np.ones(3), reflection=False)
    want = 2 * np.array([[0.6, 0.3, 0.0], [0.2, 0.1, 0.0], [0.8, 0.65, 0.5]])
    np.testing.assert_allclose(tf2.diffuse_engine(geometry, m.warp), want, rtol=0, atol=1e-15)
    # the lookup makes a pass per stop: an untrusted file is bounded before anything is built
    with pytest.raises(ValueError, match=r"^s.toml: materials.skin.warp: expected at most 256 stops, found 257$"):
        material_from_dict({"warp": [[0.0, [0.0, 0.0, 0.0]]] * 257}, "s.toml: materials.skin", tmp_path, "skin")


def test_texture2d_lookup_bilinear_clamped():
    tex = np.array([[[0.0], [1.0], [2.0]],
                    [[10.0], [11.0], [12.0]]])          # H=2 rows (y), W=3 columns (x)
    x = np.array([0.0, 0.5, 1.0, 0.25, 0.75, 2.0, -1.0])
    y = np.array([0.0, 0.0, 1.0, 0.5, 1.0, 0.0, 1.0])
    # 0.25 -> column 0.5, row 0.5: mean of 0,1,10,11 = 5.5; 0.75,y=1 -> 11.5; clamped 2.0 -> col 2
    np.testing.assert_allclose(texture2d_lookup(tex, x, y)[:, 0], [0, 1, 12, 5.5, 11.5, 2, 10])
    np.testing.assert_allclose(texture2d_lookup(np.ones((1, 1, 3)) * 0.7, x, y), np.full((7, 3), 0.7))
    out32 = texture2d_lookup(tex, x.astype(np.float32), y.astype(np.float32))
    assert out32.dtype == np.float32
    np.testing.assert_allclose(out32[:, 0], [0, 1, 12, 5.5, 11.5, 2, 10], atol=1e-5)


def test_sample_texture_wrap_and_v_up():
    tex = np.array([[[1.0], [2.0]],      # top row (v near 1)
                    [[3.0], [4.0]]])     # bottom row (v near 0)
    uv = np.array([[0.25, 0.75], [0.75, 0.25], [1.25, 0.75], [0.0, 0.75], [0.25, -0.25], [0.5, 0.5]])
    out = sample_texture(tex, uv)[:, 0]
    # centres; wrap u 1.25 == 0.25; u=0 sits halfway between column 1 (wrapped) and column 0;
    # v=-0.25 == 0.75; (0.5, 0.5) is the mean of all four
    np.testing.assert_allclose(out, [1.0, 4.0, 1.0, 1.5, 1.0, 2.5])
    near = sample_texture(tex, np.array([[0.1, 0.9], [0.9, 0.1], [0.6, 0.4]]), "nearest")[:, 0]
    np.testing.assert_allclose(near, [1.0, 4.0, 4.0])
    one = sample_texture(np.full((1, 1, 4), 0.5, np.float32), np.array([[0.3, 7.2]], np.float32))
    assert one.shape == (1, 4) and one.dtype == np.float32 and np.all(one == 0.5)
    assert sample_texture(tex[..., 0], uv).shape == (6,)


# ---------------------------------------------------------------- Fresnel (section 2)

@pytest.mark.parametrize("ranges, expected", [((0.0, 0.5, 1.0), [0.0, 0.25, 1.0, 1.0]),
                                              ((0.25, 0.5, 1.0), [0.25, 0.375, 1.0, 1.0]),
                                              # on one line (the shortcut): 0.2 + 0.4 g
                                              ((0.2, 0.4, 0.6), [0.2, 0.3, 0.6, 0.6]),
                                              ((0.6, 0.4, 0.2), [0.6, 0.5, 0.2, 0.2])])
def test_fresnel_ranges_at_ndotv_one_half_zero_and_backfacing(ranges, expected):
    # n.v = 1: f=0, g=0 -> lerp(min, mid, 0) = min
    # n.v = 0.5: f=0.5, g=0.25 -> lerp(min, mid, 0.5): 0.25 (default), 0.375 (TF2 items)
    # n.v = 0: f=1, g=1 -> lerp(mid, max, 1) = max; n.v = -0.5 clamps to f = 1
    got = T.fresnel_ranges(np.array([1.0, 0.5, 0.0, -0.5]), ranges)
    np.testing.assert_allclose(got, expected)


def test_rim_fresnel_and_view_fresnel_stay_in_unit_range_for_backfacing():
    ndotv = np.array([1.0, 0.5, 0.0, -0.3, -1.0])
    np.testing.assert_allclose(T.view_fresnel(ndotv), [0, 0.5, 1, 1, 1])
    np.testing.assert_allclose(T.rim_fresnel(ndotv), [0, 0.0625, 1, 1, 1])


def test_lobe_negative_base_fractional_exponent_is_zero_not_nan():
    out = T.lobe(np.array([-0.5, 0.5, 1.0, -1e-9]), 2.5)
    np.testing.assert_allclose(out, [0.0, 0.5 ** 2.5, 1.0, 0.0])
    big = T.lobe(np.array([0.5, 0.9, 1.0], np.float32), np.float32(150.0))
    assert big.dtype == np.float32 and np.all(np.isfinite(big))
    np.testing.assert_allclose(big, [0.5 ** 150, 0.9 ** 150, 1.0], rtol=1e-5, atol=1e-37)


def test_reflect_dot_equals_dot_with_reflected_vector():
    # n = Z, v at 60 deg in XZ, l at 45 deg in YZ: r_v = (-sqrt3/2, 0, 1/2), l.r_v = 1/2 * 1/sqrt2
    n = np.array([[0.0, 0.0, 1.0]])
    v = np.array([[math.sqrt(3) / 2, 0.0, 0.5]])
    l = np.array([[0.0, 1.0, 1.0]]) / math.sqrt(2)
    got = T.reflect_dot(T.dot(n, l), T.dot(n, v), T.dot(v, l))
    np.testing.assert_allclose(got, [0.5 / math.sqrt(2)], atol=1e-15)
    np.testing.assert_allclose(got, T.dot(l, T.reflect(v, n)), atol=1e-15)
    np.testing.assert_allclose(got, T.dot(v, T.reflect(l, n)), atol=1e-15)


def test_reflect_and_zero_length_normal_fallback():
    n = np.array([[0.0, 0.0, 1.0]])
    np.testing.assert_allclose(T.reflect(np.array([[1.0, 0.0, 1.0]]) / math.sqrt(2), n),
                               np.array([[-1.0, 0.0, 1.0]]) / math.sqrt(2))
    zero = np.zeros((2, 3))
    ng = np.array([[0.0, 2.0, 0.0], [0.0, 0.0, 0.0]])
    v = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 3.0]])
    np.testing.assert_allclose(T.shading_normal(zero, ng, v), [[0, 1, 0], [0, 0, 1]])


def test_exponent_zero_or_negative_is_rejected():
    with pytest.raises(ValueError, match="exponent"):
        T.check_exponent(np.array([25.0, 0.0]), "k_spec")
    with pytest.raises(ValueError, match="exponent"):
        T.check_exponent(-1.0, "k_spec")
    T.check_exponent(np.array([1.0, 150.0]), "k_spec")


def test_registry():
    assert set(MODELS) == {"lambert", "half_lambert", "gooch", "lake", "xtoon", "tf2"}
    assert get_model("gooch").NAME == "gooch"
    with pytest.raises(ValueError, match="'phong'.*expected one of"):
        get_model("phong")


@pytest.mark.parametrize("up,expected_ndotu", [((0.0, 1.0, 0.0), 0.6), ((0.0, -1.0, 0.0), -0.6),
                                              ((0.0, 0.6, 0.8), 0.6 * 0.6 + 0.8 * 0.8)])
def test_dedicated_rim_takes_n_dot_up_for_axis_and_oblique_up(up, expected_ndotu):
    """a(v) rim_boost sat(f_r k_r (n.u)) with n = (0, 0.6, 0.8), v = +Z: n.v = 0.8, f_r = 0.2^4."""
    from reference_shading.shading import tf2

    n = np.array([[0.0, 0.6, 0.8]] * 2)
    v = np.array([[0.0, 0.0, 1.0]] * 2)
    cube = np.tile([0.5, 0.25, 0.125], (6, 1))
    out = tf2.dedicated_rim(n, v, np.array(up), cube, np.array([1.0, 0.5]), rim_boost=2.0)
    f_r = 0.2 ** 4
    for row, k_r in enumerate((1.0, 0.5)):
        weight = 2.0 * min(max(f_r * k_r * expected_ndotu, 0.0), 1.0)
        np.testing.assert_allclose(out[row], weight * np.array([0.5, 0.25, 0.125]), rtol=1e-12, atol=1e-15)


def test_surface_normal_trusts_unit_normals_only_when_told():
    from reference_shading.shading.common import Surface
    from reference_shading.shading.terms import surface_normal
    n = np.array([[0.0, 0.0, 2.0], [0.0, 0.0, 0.0]], np.float32)
    ng = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], np.float32)
    z = np.zeros(2, np.float32)
    s = Surface(n=n, ng=ng, v=ng, p=np.zeros((2, 3)), uv=np.zeros((2, 2)), depth=z, k_d=np.ones((2, 3)),
                k_s=z, k_spec=z + 1, k_r=z)
    np.testing.assert_array_equal(surface_normal(s, np.float32), [[0, 0, 1], [1, 0, 0]])   # normalized, ng fallback
    s.unit_normals = True
    assert surface_normal(s, np.float32) is n or np.array_equal(surface_normal(s, np.float32), n)
