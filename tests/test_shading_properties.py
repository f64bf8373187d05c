"""Hypothesis properties of the shading terms and models: finite, non-negative, in range (SHADING.md 5)."""
import numpy as np
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from assets import nonempty
from reference_shading.scene import Material
from reference_shading.shading import MODELS, get_model
from reference_shading.shading import terms as T
from reference_shading.shading.ambient import ambient_cube
from reference_shading.shading.common import LightSample, Surface
from reference_shading.shading.ramps import ramp_from_stops, ramp_lookup, sample_texture

M = 8   # samples per example

finite = st.floats(-1.0, 1.0, allow_nan=False, width=64)
vec_rows = arrays(np.float64, (M, 3), elements=finite)
colour_rows = arrays(np.float64, (M, 3), elements=st.floats(0.0, 4.0, width=64))
unit01 = arrays(np.float64, (M,), elements=st.floats(0.0, 1.0, width=64))


def unit(x, fallback=(0.0, 0.0, 1.0)):
    length = np.linalg.norm(x, axis=1, keepdims=True)
    return np.where(length > 1e-6, x / np.maximum(length, 1e-300), np.asarray(fallback))


@settings(max_examples=60, deadline=None)
@given(ndotv=arrays(np.float64, (M,), elements=st.floats(-1.5, 1.5, width=64)),
       lo=st.floats(0, 1), mid=st.floats(0, 1), hi=st.floats(0, 1))
def test_fresnel_terms_in_range(ndotv, lo, mid, hi):
    f = T.view_fresnel(ndotv)
    fr = T.rim_fresnel(ndotv)
    fs = T.fresnel_ranges(ndotv, (lo, mid, hi))
    assert np.all((f >= 0) & (f <= 1)) and np.all((fr >= 0) & (fr <= 1))
    assert np.all(fs >= min(lo, mid, hi) - 1e-12) and np.all(fs <= max(lo, mid, hi) + 1e-12)
    # the default ranges are (1 - n.v)^2 (a second formula)
    np.testing.assert_allclose(T.fresnel_ranges(ndotv, (0.0, 0.5, 1.0)), np.clip(1 - ndotv, 0, 1) ** 2, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(base=arrays(np.float64, (M,), elements=st.floats(-2, 2, width=64)), k=st.floats(1.0, 150.0))
def test_lobe_in_unit_range(base, k):
    out = T.lobe(base, k)
    assert np.all(np.isfinite(out)) and np.all((out >= 0) & (out <= 1))
    assert np.all(out[base <= 0] == 0)


@settings(max_examples=60, deadline=None)
@given(x=vec_rows, c=arrays(np.float64, (6, 3), elements=st.floats(0, 1, width=64)))
def test_ambient_cube_is_convex_mix_of_faces(x, c):
    a = ambient_cube(unit(x), c)
    assert np.all(a >= -1e-12) and np.all(a <= c.max(axis=0) + 1e-12)
    u = ambient_cube(unit(x), np.tile(c[0], (6, 1)))
    np.testing.assert_allclose(u, np.tile(c[0], (M, 1)), atol=1e-12)


def _ambient_reference(x, c):
    """a(x) row by row, the face picked by an explicit branch (SHADING.md section 3)."""
    return np.array([sum(r[i] ** 2 * c[2 * i if r[i] >= 0 else 2 * i + 1] for i in range(3)) for r in x])


@settings(max_examples=80, deadline=None)
@given(x=vec_rows, c=arrays(np.float64, (6, 3), elements=st.sampled_from([0.0, 0.25, 0.5, 1.0])),
       equal_axes=st.sets(st.integers(0, 2)))
def test_ambient_cube_shortcuts_match_the_branching_formula(x, c, equal_axes):
    """Faces that are black or equal to their opposite take shortcuts (ambient.py); a few values
    drawn from four make zeros, equal pairs and uniform channels common."""
    c = c.copy()
    for axis in equal_axes:
        c[2 * axis + 1] = c[2 * axis]
    n = unit(x)
    np.testing.assert_allclose(ambient_cube(n, c), _ambient_reference(n, c), atol=1e-12)
    n32 = n.astype(np.float32)
    np.testing.assert_allclose(ambient_cube(n32, c), _ambient_reference(n32.astype(np.float64), c), atol=1e-6)


@settings(max_examples=60, deadline=None)
@given(t=arrays(np.float64, (M,), elements=st.floats(-3, 3, width=64)), m=st.integers(1, 9),
       uv=arrays(np.float64, (M, 2), elements=st.floats(-5, 5, width=64)))
def test_lookups_stay_within_texel_range(t, m, uv):
    ramp = np.linspace(0.2, 0.9, m * 3).reshape(m, 3)
    for filt in ("linear", "nearest"):
        out = ramp_lookup(ramp, t, filt)
        assert out.shape == (M, 3)
        assert np.all(out >= 0.2 - 1e-12) and np.all(out <= 0.9 + 1e-12)
    tex = np.linspace(0.1, 0.8, m * 2 * 3).reshape(m, 2, 3)
    out = sample_texture(tex, uv)
    assert np.all(out >= 0.1 - 1e-12) and np.all(out <= 0.8 + 1e-12)


@settings(max_examples=60, deadline=None)
@given(pos=st.lists(st.sampled_from([0.0, 0.125, 0.3, 0.5, 0.7, 1.0]) | st.floats(0, 1), min_size=1, max_size=7),
       data=st.data(), t=arrays(np.float64, (M,), elements=st.floats(-0.5, 1.5, width=64)))
def test_colour_stops_equal_np_interp_on_the_stops(pos, data, t):
    """Exact stop evaluation is np.interp's piecewise-linear function of the sorted stops (repeated
    positions included: np.interp also takes the later stop there), channel by channel."""
    cols = data.draw(arrays(np.float64, (len(pos), 3), elements=st.floats(0, 4, width=64)))
    ramp = ramp_from_stops(list(zip(pos, cols.tolist())))
    order = np.argsort(pos, kind="stable")
    p, c = np.asarray(pos)[order], cols[order]
    want = np.stack([np.interp(np.clip(t, 0, 1), p, c[:, ch]) for ch in range(3)], axis=1)
    np.testing.assert_allclose(ramp_lookup(ramp, t), want, rtol=1e-12, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(n=vec_rows, v=vec_rows, l1=vec_rows, l2=vec_rows, c=colour_rows, kd=arrays(np.float64, (M, 3),
       elements=st.floats(0, 1, width=64)), ks=unit01, kr=unit01,
       k_spec=st.floats(1.0, 150.0), k_rim=st.floats(0.5, 150.0),
       cube=arrays(np.float64, (6, 3), elements=st.floats(0, 2, width=64)),
       ranges=st.tuples(st.floats(0, 1), st.floats(0, 1), st.floats(0, 1)),
       zero_normals=st.booleans())
def test_all_models_finite_and_non_negative(n, v, l1, l2, c, kd, ks, kr, k_spec, k_rim, cube, ranges,
                                            zero_normals):
    n = unit(n)
    if zero_normals:
        n[::3] = 0.0          # degenerate normals: fall back to ng
    v = unit(v, (1.0, 0.0, 0.0))
    s = Surface(n=n, ng=unit(v), v=v, p=np.zeros((M, 3)), uv=np.zeros((M, 2)),
                depth=np.linspace(0.5, 5.0, M), k_d=kd, k_s=ks, k_spec=np.full(M, k_spec), k_r=kr)
    lights = [LightSample(l=unit(l1), c=c), LightSample(l=unit(l2, (0.0, 1.0, 0.0)), c=c[::-1].copy())]
    up = np.array([0.0, 1.0, 0.0])
    for name, model in nonempty(MODELS, "shading models").items():
        variants = ("engine", "paper") if name == "tf2" else ("engine",)
        for variant in variants:
            mat = Material(model=name, variant=variant, exponent=k_spec, rim_exponent=k_rim,
                           fresnel_ranges=ranges, rim_boost=2.0, params={"detail": "orientation", "r": 2.5}
                           if name == "xtoon" else {})
            out = model.shade(s, lights, cube, up, mat, frozenset(model.TERMS))
            assert out.shape == (M, 3)
            assert np.all(np.isfinite(out)), (name, variant)
            assert np.all(out >= 0), (name, variant)


@settings(max_examples=30, deadline=None)
@given(n=vec_rows, v=vec_rows, l1=vec_rows, c=colour_rows, ks=unit01, kr=unit01,
       k_spec=st.floats(1.0, 150.0), variant=st.sampled_from(["engine", "paper"]),
       drop=st.sampled_from(["specular", "rim", "dedicated_rim", "ambient", "diffuse"]))
def test_tf2_terms_add_up_monotonically(n, v, l1, c, ks, kr, k_spec, variant, drop):
    """Every TF2 term is >= 0, so leaving one out never brightens any channel."""
    tf2 = get_model("tf2")
    n = unit(n)
    v = unit(v, (1.0, 0.0, 0.0))
    s = Surface(n=n, ng=n, v=v, p=np.zeros((M, 3)), uv=np.zeros((M, 2)), depth=np.ones(M),
                k_d=np.full((M, 3), 0.5), k_s=ks, k_spec=np.full(M, k_spec), k_r=kr)
    ls = [LightSample(l=unit(l1), c=c)]
    cube = np.full((6, 3), 0.3)
    mat = Material(variant=variant, exponent=k_spec)
    full = tf2.shade(s, ls, cube, np.array([0.0, 1.0, 0.0]), mat, frozenset(tf2.TERMS))
    part = tf2.shade(s, ls, cube, np.array([0.0, 1.0, 0.0]), mat, frozenset(tf2.TERMS) - {drop})
    assert np.all(part <= full + 1e-12)
