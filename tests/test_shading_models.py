"""Each shading model on single-sample inputs against hand values; engine vs paper; the term contract."""
import math

import numpy as np
import pytest

from reference_shading.scene import Material
from reference_shading.shading import MODELS, get_model
from reference_shading.shading.common import LightSample, Surface

S3 = math.sqrt(3.0)
Z = np.array([0.0, 0.0, 1.0])


def surface(n, v=(0.0, 0.0, 1.0), k_d=(0.5, 0.5, 0.5), k_s=1.0, k_spec=25.0, k_r=1.0, depth=1.0,
            dtype=np.float64):
    n = np.atleast_2d(np.asarray(n, dtype))
    m = len(n)
    v = np.broadcast_to(np.asarray(v, dtype), (m, 3)).copy()
    return Surface(n=n, ng=n.copy(), v=v, p=np.zeros((m, 3), dtype), uv=np.zeros((m, 2), dtype),
                   depth=np.broadcast_to(np.asarray(depth, dtype), (m,)).copy(),
                   k_d=np.broadcast_to(np.asarray(k_d, dtype), (m, 3)).copy(),
                   k_s=np.full(m, k_s, dtype), k_spec=np.full(m, k_spec, dtype), k_r=np.full(m, k_r, dtype))


def light(l, c=(1.0, 1.0, 1.0), m=1, dtype=np.float64):
    return LightSample(l=np.tile(np.asarray(l, dtype), (m, 1)), c=np.tile(np.asarray(c, dtype), (m, 1)))


def black():
    return np.zeros((6, 3))


# ---------------------------------------------------------------- simple models

def test_lambert_hand_values_and_black_in_shadow():
    lam = get_model("lambert")
    s = surface([Z, -Z])
    l = light((math.sqrt(3) / 2, 0.0, 0.5), c=(1.0, 0.5, 0.25), m=2)     # n.l = 0.5 and -0.5
    out = lam.shade(s, [l], black(), Z, Material(model="lambert"), frozenset({"diffuse"}))
    np.testing.assert_allclose(out, [[0.25, 0.125, 0.0625], [0, 0, 0]], atol=1e-15)
    amb = np.full((6, 3), 0.2)
    out = lam.shade(s, [l], amb, Z, Material(model="lambert"), frozenset({"ambient", "diffuse"}))
    np.testing.assert_allclose(out, [[0.35, 0.225, 0.1625], [0.1, 0.1, 0.1]], atol=1e-15)


def test_half_lambert_hand_values():
    hl = get_model("half_lambert")
    s = surface([Z, (1.0, 0.0, 0.0), -Z])
    out = hl.shade(s, [light(Z, m=3)], black(), Z, Material(model="half_lambert"), hl.TERMS)
    # n.l = 1, 0, -1 -> h^2 = 1, 0.25, 0; times k_d 0.5
    np.testing.assert_allclose(out[:, 0], [0.5, 0.125, 0.0])


def test_gooch_warm_faces_the_light_cool_in_shadow():
    g = get_model("gooch")
    s = surface([Z, (1.0, 0.0, 0.0), -Z])
    out = g.shade(s, [light(Z, m=3)], black(), Z, Material(model="gooch"), g.TERMS)
    # k_d = 0.5: warm = (0.4,0.4,0) + 0.6*0.5 = (0.7,0.7,0.3); cool = (0,0,0.4) + 0.2*0.5 = (0.1,0.1,0.5)
    np.testing.assert_allclose(out, [[0.7, 0.7, 0.3], [0.4, 0.4, 0.4], [0.1, 0.1, 0.5]], atol=1e-15)
    assert out[2, 2] > out[2, 0] and out[0, 0] > out[0, 2]
    # custom params: warm = (0.3, 0.3, 0) + 1 * 0.5 = (0.8, 0.8, 0.5), cool = (0, 0, 0.2); no light: all cool
    mat = Material(model="gooch", params={"b": 0.2, "y": 0.3, "alpha": 0.0, "beta": 1.0})
    out = g.shade(s, [light(Z, m=3)], black(), Z, mat, g.TERMS)
    np.testing.assert_allclose(out, [[0.8, 0.8, 0.5], [0.4, 0.4, 0.35], [0.0, 0.0, 0.2]], atol=1e-15)
    np.testing.assert_allclose(g.shade(s, [], black(), Z, mat, g.TERMS), np.tile([0.0, 0.0, 0.2], (3, 1)), atol=1e-15)
    with pytest.raises(ValueError, match="params.b"):
        g.shade(s, [], black(), Z, Material(model="gooch", params={"b": "blue"}), g.TERMS)


def test_gooch_blend_follows_the_normal_alone_as_printed():
    """Gooch et al. 1998: t = (1 + n.l)/2, I = t k_warm + (1 - t) k_cool. The key light's colour,
    brightness and cast shadow do not enter the blend (c_0 = half grey, or 0 in shadow)."""
    g = get_model("gooch")
    s = surface([Z, (1.0, 0.0, 0.0), -Z])
    want = [[0.7, 0.7, 0.3], [0.4, 0.4, 0.4], [0.1, 0.1, 0.5]]        # k_d = 0.5, t = 1, 1/2, 0
    for c in ((0.5, 0.5, 0.5), (0.0, 0.0, 0.0), (3.0, 0.2, 0.1)):
        np.testing.assert_allclose(g.shade(s, [light(Z, c=c, m=3)], black(), Z, Material(model="gooch"), g.TERMS),
                                   want, atol=1e-15)


def test_gooch_key_light_weight_option_dims_the_warm_side_by_the_key_luminance():
    """The documented deviation, off by default: t = sat(Y(c_0)) (1 + n.l_0)/2, so the key light's
    brightness and shadow visibility steer the tone (a shadowed point is fully cool)."""
    g = get_model("gooch")
    s = surface([Z, (1.0, 0.0, 0.0), -Z])
    mat = Material(model="gooch", params={"key_light_weight": True})
    # Y(0.5 grey) = 0.5: t = 0.5, 0.25, 0 -> t warm + (1 - t) cool with warm (0.7,0.7,0.3), cool (0.1,0.1,0.5)
    out = g.shade(s, [light(Z, c=(0.5, 0.5, 0.5), m=3)], black(), Z, mat, g.TERMS)
    np.testing.assert_allclose(out, [[0.4, 0.4, 0.4], [0.25, 0.25, 0.45], [0.1, 0.1, 0.5]], atol=1e-15)
    out = g.shade(s, [light(Z, c=(0.0, 0.0, 0.0), m=3)], black(), Z, mat, g.TERMS)
    np.testing.assert_allclose(out, np.tile([0.1, 0.1, 0.5], (3, 1)), atol=1e-15)
    with pytest.raises(ValueError, match="params.key_light_weight: expected true or false"):
        g.shade(s, [], black(), Z, Material(model="gooch", params={"key_light_weight": 1}), g.TERMS)


def test_lake_flat_bands_boundary_and_pseudo_specular():
    lk = get_model("lake")
    ndotl = np.array([-0.5, 0.3, 0.49, 0.51, 0.7, 0.94, 1.0])
    n = np.stack([np.sqrt(1 - ndotl ** 2), np.zeros_like(ndotl), ndotl], axis=1)
    s = surface(n)
    mat = Material(model="lake")
    out = lk.shade(s, [light(Z, m=len(n))], black(), Z, mat, lk.TERMS)
    # levels 0.45 / 1.0 split at 0.5; band from 0.95: 0.5*(1-0.75) + 0.75 = 0.875
    np.testing.assert_allclose(out[:, 1], [0.225, 0.225, 0.225, 0.5, 0.5, 0.5, 0.875], atol=1e-12)
    only_diffuse = lk.shade(s, [light(Z, m=len(n))], black(), Z, mat, frozenset({"diffuse"}))
    np.testing.assert_allclose(only_diffuse[-1], [0.5, 0.5, 0.5])
    three = Material(model="lake", params={"levels": [0.2, 0.6, 1.0], "boundaries": [0.25, 0.75],
                                           "specular_start": 1.0})
    out = lk.shade(s, [light(Z, m=len(n))], black(), Z, three, frozenset({"diffuse"}))
    np.testing.assert_allclose(out[:, 0], [0.1, 0.3, 0.3, 0.3, 0.3, 0.5, 0.5], atol=1e-12)
    # cast shadow (c = 0) and no light at all: the darkest band, never black
    for lights in ([light(Z, c=(0, 0, 0), m=len(n))], []):
        out = lk.shade(s, lights, black(), Z, mat, lk.TERMS)
        np.testing.assert_allclose(out, np.full((len(n), 3), 0.225), atol=1e-12)
    # light colour enters by luminance: Y((1, 0.5, 0.25)) = 0.2126 + 0.3576 + 0.01805 = 0.58825;
    # n.l = 1 -> t = 0.58825 (lit band, no highlight); n.l = 0.7 -> t = 0.4118 (shadow band)
    out = lk.shade(s, [light(Z, c=(1.0, 0.5, 0.25), m=len(n))], black(), Z, mat, lk.TERMS)
    np.testing.assert_allclose(out[[4, 6], 0], [0.225, 0.5], atol=1e-12)
    # two half-luminance lights add before the lookup: 0.5 * 1 + 0.5 * 1 = 1 -> the highlight band
    half = (0.5, 0.5, 0.5)
    out = lk.shade(s, [light(Z, c=half, m=len(n)), light(Z, c=half, m=len(n))], black(), Z, mat, lk.TERMS)
    np.testing.assert_allclose(out[-1], [0.875] * 3, atol=1e-12)
    with pytest.raises(ValueError, match="params.boundaries"):
        lk.shade(s, [], black(), Z, Material(model="lake", params={"boundaries": [0.7, 0.2]}), lk.TERMS)


def test_xtoon_orientation_depth_highlight_and_texture():
    xt = get_model("xtoon")
    kd = (0.5, 0.25, 1.0)
    # n = Z; v = Z (D = 1) and v along X (n.v = 0, D = 0)
    s = surface([Z, Z], v=[[0, 0, 1.0], [1.0, 0, 0]], k_d=kd)
    s.v = np.array([[0, 0, 1.0], [1.0, 0, 0]])
    mat = Material(model="xtoon", params={"detail": "orientation", "r": 1.0})
    out = xt.shade(s, [light(Z, m=2)], black(), Z, mat, xt.TERMS)
    # x = 1 (lit): base = k_d; D = 1 -> k_d; D = 0 -> grey of Y(k_d) = 0.2126*0.5+0.7152*0.25+0.0722
    y = 0.2126 * 0.5 + 0.7152 * 0.25 + 0.0722 * 1.0
    np.testing.assert_allclose(out, [kd, [y, y, y]], atol=1e-12)
    out = xt.shade(s, [light(-Z, m=2)], black(), Z, mat, xt.TERMS)   # x = 0: k_d * shadow (0.2,0.25,0.45)
    np.testing.assert_allclose(out[0], [0.1, 0.0625, 0.45], atol=1e-12)
    # depth: z_min = 1, r = 4: z = 1, 2, 4, 8 -> D = 1, 0.5, 0, 0 with an explicit 2x2 texture
    tex = np.array([[[0.0, 0, 0], [1.0, 0, 0]],      # row 0: D = 0
                    [[0.0, 0, 1], [1.0, 0, 1]]])     # row 1: D = 1
    sd = surface([Z] * 4, depth=0.0)
    sd.depth = np.array([1.0, 2.0, 4.0, 8.0])
    mat = Material(model="xtoon", params={"detail": "depth", "z_min": 1.0, "r": 4.0, "texture": tex})
    out = xt.shade(sd, [light((1.0, 0, 0), m=4)], black(), Z, mat, xt.TERMS)   # n.l = 0 -> x = 0.5
    np.testing.assert_allclose(out, [[0.5, 0, 1], [0.5, 0, 0.5], [0.5, 0, 0], [0.5, 0, 0]], atol=1e-12)
    # default z_min is the smallest depth: same answer
    del mat.params["z_min"]
    out2 = xt.shade(sd, [light((1.0, 0, 0), m=4)], black(), Z, mat, xt.TERMS)
    np.testing.assert_allclose(out2, out, atol=1e-12)
    # highlight: light along n, v along n -> v.r_l = 1 -> D = 1; v at 60 deg -> v.r = 0.5, D = 0.5^8
    sh = surface([Z, Z])
    sh.v = np.array([[0, 0, 1.0], [S3 / 2, 0, 0.5]])
    mat = Material(model="xtoon", params={"detail": "highlight", "s": 8.0, "texture": tex})
    out = xt.shade(sh, [light(Z, m=2)], black(), Z, mat, xt.TERMS)
    np.testing.assert_allclose(out[:, 2], [1.0, 0.5 ** 8], atol=1e-12)
    # highlight D follows the key (first) light only; a shadowed key light gives the darkest tone x = 0
    out = xt.shade(sh, [light(Z, m=2), light((1.0, 0, 0), c=(0, 0, 0), m=2)], black(), Z, mat, xt.TERMS)
    np.testing.assert_allclose(out[:, 2], [1.0, 0.5 ** 8], atol=1e-12)
    out = xt.shade(sh, [light(Z, c=(0, 0, 0), m=2)], black(), Z, mat, xt.TERMS)
    np.testing.assert_allclose(out[:, 0], [0.0, 0.0], atol=1e-12)        # column 0 of the texture
    mat_o = Material(model="xtoon", params={"detail": "orientation", "r": 1.0})
    out = xt.shade(s, [], black(), Z, mat_o, xt.TERMS)                    # no light: k_d * shadow at D = 1
    np.testing.assert_allclose(out[0], [0.1, 0.0625, 0.45], atol=1e-12)
    with pytest.raises(ValueError, match="params.r"):
        xt.shade(sd, [], black(), Z, Material(model="xtoon", params={"detail": "depth", "r": 0.5}), xt.TERMS)
    with pytest.raises(ValueError, match="params.detail"):
        xt.shade(sd, [], black(), Z, Material(model="xtoon", params={"detail": "fog"}), xt.TERMS)


# ---------------------------------------------------------------- TF2: engine vs paper (sections 1-2)

def _tf2_case(variant, **kw):
    """n = +Z = up; v at 60 deg (n.v = 0.5); light 1 along r_v (n.l = 0.5, l.r_v = 1); light 2 along n."""
    cube = np.array([[0.4] * 3, [9.0] * 3, [9.0] * 3, [9.0] * 3, [0.2] * 3, [9.0] * 3])
    s = surface([Z], v=(S3 / 2, 0.0, 0.5), k_spec=8.0, k_r=kw.pop("k_r", 1.0))
    lights = [light((-S3 / 2, 0.0, 0.5)), light(Z)]
    mat = Material(model="tf2", variant=variant, exponent=8.0, **kw)
    tf2 = get_model("tf2")
    return tf2.shade(s, lights, cube, Z, mat, tf2.TERMS)[0]


def test_tf2_engine_and_paper_differ_by_the_written_out_amount():
    # Shared: f = 0.5, f_s = 0.25 (default ranges == paper (1-n.v)^2), f_r = 0.0625, a(n) = C[+Z] = 0.2,
    # a(v) = 0.75 C[+X] + 0.25 C[+Z] = 0.35, k_d = 0.5, k_spec = 8, k_rim = 4, n.u = 1.
    # engine: diffuse = 0.5 (0.2 + 0.75^2 + 1^2) = 0.88125
    #   S = (0.5*1 + 1*0.5^8) * 0.25 = 0.1259765625;  R = (0.5*1 + 1*0.5^4) * 0.0625 = 0.03515625
    #   S' = max(S, R) = 0.1259765625;  dedicated = 0.35 * sat(0.0625) = 0.021875
    engine = 0.88125 + 0.1259765625 + 0.021875
    # paper: diffuse = 0.5 (0.2 + 0.75 + 1) = 0.975 (gamma 1, no warp)
    #   light 1: max(0.25 * 1, 0.0625 * 1) = 0.25 (no sat(n.l) mask);  light 2: max(0.25 * 2^-8, 0.0625 * 2^-4)
    #   = 0.00390625;  dedicated = 1 * 0.0625 * 0.35 = 0.021875
    paper = 0.975 + 0.25390625 + 0.021875
    e = _tf2_case("engine")
    p = _tf2_case("paper")
    np.testing.assert_allclose(e, [1.0291015625] * 3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(e, [engine] * 3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(p, [1.25078125] * 3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(p, [paper] * 3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(p - e, [0.2216796875] * 3, rtol=0, atol=1e-12)
    # the engine takes the max AFTER summing: per-light max (with its masks) would give
    # max(0.125, 0.03125) + max(0.25*2^-8, 0.0625*2^-4) = 0.12890625 instead of 0.1259765625
    per_light = 0.88125 + 0.12890625 + 0.021875
    assert abs(e[0] - per_light) == pytest.approx(0.0029296875, abs=1e-12)


def _tf2_view(variant, k_s, terms=("specular", "rim"), **kw):
    """The view-dependent part alone (specular, rim): n = Z, v at 60 degrees to it (n.v = 0.5),
    light 1 mirrored about n (v.r = 1, n.l = 0.5) and light 2 along n (v.r = 0.5, n.l = 1)."""
    s = surface([Z], v=(S3 / 2, 0.0, 0.5), k_s=k_s, k_spec=8.0)
    lights = [light((-S3 / 2, 0.0, 0.5)), light(Z)]
    tf2 = get_model("tf2")
    return tf2.shade(s, lights, black(), Z, Material(variant=variant, exponent=8.0, **kw), frozenset(terms))[0]


def test_tf2_paper_specular_mask_multiplies_both_lobes():
    # paper: sum_i c_i k_s max(f_s (v.r_i)^k_spec, f_r k_r (v.r_i)^k_rim); f = 0.5, f_s = f^2 = 1/4,
    # f_r = f^4 = 1/16, k_r = 1, k_spec = 8, k_rim = 4.
    #   light 1: max(1/4 * 1, 1/16 * 1) = 1/4 (spec wins);  light 2: max(1/4 * 2^-8, 1/16 * 2^-4) = 2^-8 (rim wins)
    k_s = 0.5
    want = k_s * 0.25 + k_s * 2.0 ** -8          # k_s outside the max: the rim lobe is masked too
    np.testing.assert_allclose(_tf2_view("paper", k_s), [want] * 3, rtol=0, atol=1e-15)
    # a zero specular mask leaves no view-dependent light at all, rim included
    np.testing.assert_array_equal(_tf2_view("paper", 0.0), np.zeros(3))
    assert get_model("tf2").terms_needed(Material(variant="paper", specular_mask=0.0), [light(Z)]) \
        == frozenset({"ambient", "diffuse", "dedicated_rim"})


def test_tf2_engine_specular_mask_leaves_the_rim_alone():
    # engine (Source SDK skin shader), unchanged: S = (sum_i c_i sat(n.l_i) (v.r_i)^8) k_s f_s,
    # R = (sum_i c_i sat(n.l_i) (v.r_i)^4) k_r f_r, max(S, R) after the sums.
    #   sums: spec 0.5 * 1 + 1 * 2^-8, rim 0.5 * 1 + 1 * 2^-4
    k_s = 0.1
    spec = (0.5 + 2.0 ** -8) * k_s * 0.25         # 0.0125977
    rim = (0.5 + 2.0 ** -4) * 1.0 * 0.0625        # 0.0351563: wins, not scaled by k_s
    np.testing.assert_allclose(_tf2_view("engine", k_s), [max(spec, rim)] * 3, rtol=0, atol=1e-15)
    assert get_model("tf2").terms_needed(Material(specular_mask=0.0), [light(Z)]) \
        == frozenset({"ambient", "diffuse", "rim", "dedicated_rim"})


@pytest.mark.parametrize("variant", ["paper", "engine"])
def test_tf2_fresnel_ranges_are_the_specular_fresnel_of_both_variants(variant):
    # f_s from (min, mid, max) = (0.25, 0.5, 1) at n.v = 0.5: g = f^2 = 1/4 < 1/2 -> lerp(0.25, 0.5, 2g) = 0.375
    # (the default (0, 0.5, 1) gives f^2 = 0.25). The spec lobe alone:
    # paper: sum_i c_i k_s f_s (v.r_i)^8 = 0.375 (1 + 2^-8); engine masks by sat(n.l): 0.375 (0.5 + 2^-8)
    lobes = {"paper": 1.0 + 2.0 ** -8, "engine": 0.5 + 2.0 ** -8}[variant]
    out = _tf2_view(variant, 1.0, ["specular"], fresnel_ranges=(0.25, 0.5, 1.0))
    np.testing.assert_allclose(out, [0.375 * lobes] * 3, rtol=0, atol=1e-15)
    np.testing.assert_allclose(_tf2_view(variant, 1.0, ["specular"]), [0.25 * lobes] * 3, rtol=0, atol=1e-15)


def test_tf2_rim_boost_and_saturated_dedicated_rim():
    # n = up = Z, v grazing along +X: n.v = 0 -> f_r = 1; a(v) = C[+X]; k_r = 2 (a boosted mask)
    cube = np.array([[0.4, 0.2, 0.1], [9.0] * 3, [9.0] * 3, [9.0] * 3, [0.0] * 3, [9.0] * 3])
    s = surface([Z], v=(1.0, 0.0, 0.0), k_r=2.0, k_d=(0, 0, 0))
    tf2 = get_model("tf2")
    only = frozenset({"dedicated_rim"})
    e = tf2.shade(s, [], cube, Z, Material(variant="engine", rim_boost=2.0), only)[0]
    p = tf2.shade(s, [], cube, Z, Material(variant="paper", rim_boost=2.0), only)[0]
    # engine: a(v) * 2 * sat(1 * 2 * 1) = 2 a(v); paper: sat(n.u) f_r k_r a(v) * boost = 4 a(v)
    np.testing.assert_allclose(e, [0.8, 0.4, 0.2], atol=1e-15)
    np.testing.assert_allclose(p, [1.6, 0.8, 0.4], atol=1e-15)
    # n.u < 0: both clamp to nothing
    s.n = -s.n.copy()
    s.ng = s.n.copy()
    for variant in ("engine", "paper"):
        out = tf2.shade(s, [], cube, Z, Material(variant=variant, rim_boost=2.0), only)
        assert np.array_equal(out, np.zeros((1, 3)))


def test_tf2_item_fresnel_ranges_and_phong_tint_boost():
    # engine, one light along n, v = n: f = 0 -> f_s = min of the ranges
    tf2 = get_model("tf2")
    s = surface([Z], v=Z, k_d=(0, 0, 0), k_spec=25.0)
    mat = Material(fresnel_ranges=(0.25, 0.5, 1.0), phong_boost=0.1, phong_tint=(1.0, 0.5, 0.0))
    out = tf2.shade(s, [light(Z)], black(), Z, mat, frozenset({"specular"}))[0]
    # spec = 1 * 1 * 1^25 * k_s 1 * f_s 0.25 * boost 0.1 = 0.025, times the tint
    np.testing.assert_allclose(out, [0.025, 0.0125, 0.0], atol=1e-15)


def test_tf2_warp_ramp_engine_doubles_paper_does_not():
    tf2 = get_model("tf2")
    ramp = np.array([[0.0, 0.0, 0.0], [0.3, 0.3, 0.3], [1.0, 1.0, 1.0]])
    s = surface([(1.0, 0.0, 0.0)], k_d=(1, 1, 1))       # n.l = 0 -> h = 0.5 -> ramp 0.3
    e = tf2.shade(s, [light(Z)], black(), Z, Material(warp=ramp), frozenset({"diffuse"}))[0]
    p = tf2.shade(s, [light(Z)], black(), Z, Material(warp=ramp, variant="paper"), frozenset({"diffuse"}))[0]
    np.testing.assert_allclose(e, [0.6] * 3, atol=1e-15)
    np.testing.assert_allclose(p, [0.3] * 3, atol=1e-15)
    # paper classic half Lambert gamma = 2 without warp: 0.5^2
    p2 = tf2.shade(s, [light(Z)], black(), Z, Material(variant="paper", half_lambert=(0.5, 0.5, 2.0)),
                   frozenset({"diffuse"}))[0]
    np.testing.assert_allclose(p2, [0.25] * 3, atol=1e-15)


# ---------------------------------------------------------------- numerical traps (section 5)

def test_tf2_backfacing_grazing_and_zero_normals_stay_finite():
    tf2 = get_model("tf2")
    n = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    s = surface(n, v=Z, k_spec=2.5)
    s.ng = np.array([[0.0, 0.0, 1.0]] * 3)
    cube = np.full((6, 3), 0.3)
    for variant in ("engine", "paper"):
        out = tf2.shade(s, [light((0.6, 0.0, 0.8), m=3), light((-0.6, 0.0, -0.8), m=3)], cube, Z,
                        Material(variant=variant, exponent=2.5, rim_exponent=0.5), tf2.TERMS)
        assert np.all(np.isfinite(out)) and np.all(out >= 0)
        # the zero-length normal falls back to the geometric normal (+Z)
        ref = surface([Z], v=Z, k_spec=2.5)
        want = tf2.shade(ref, [light((0.6, 0.0, 0.8)), light((-0.6, 0.0, -0.8))], cube, Z,
                         Material(variant=variant, exponent=2.5, rim_exponent=0.5), tf2.TERMS)
        np.testing.assert_allclose(out[2], want[0], atol=1e-15)


def test_exponent_150_float32_and_bad_exponents():
    tf2 = get_model("tf2")
    s = surface([Z, (0.6, 0.0, 0.8)], v=(0.0, 0.6, 0.8), k_spec=150.0, dtype=np.float32)
    out = tf2.shade(s, [light((0.0, -0.6, 0.8), m=2, dtype=np.float32)], np.full((6, 3), 0.1, np.float32),
                    Z, Material(exponent=150.0), tf2.TERMS)
    assert out.dtype == np.float32 and np.all(np.isfinite(out))
    with pytest.raises(ValueError, match="exponent"):
        tf2.shade(s, [], black(), Z, Material(exponent=0.0), tf2.TERMS)
    bad = surface([Z], k_spec=-1.0)
    with pytest.raises(ValueError, match="k_spec"):
        tf2.shade(bad, [light(Z)], black(), Z, Material(), tf2.TERMS)
    with pytest.raises(ValueError, match="variant"):
        tf2.shade(bad, [], black(), Z, Material(variant="game"), tf2.TERMS)
    with pytest.raises(ValueError, match="terms"):
        tf2.shade(bad, [], black(), Z, Material(), frozenset({"sparkle"}))


@pytest.mark.parametrize("name", sorted(MODELS))
def test_every_model_keeps_float32_shape_and_handles_empty(name):
    model = get_model(name)
    s = surface([Z, (0.6, 0.0, 0.8)], v=(0.0, 0.6, 0.8), dtype=np.float32)
    out = model.shade(s, [light((0.0, 0.0, 1.0), m=2, dtype=np.float32)], np.full((6, 3), 0.1, np.float32),
                      np.array([0, 0, 1.0], np.float32), Material(model=name), model.TERMS)
    assert out.shape == (2, 3) and out.dtype == np.float32
    empty = surface(np.zeros((0, 3)))
    out = model.shade(empty, [light(Z, m=0)], black(), Z, Material(model=name), model.TERMS)
    assert out.shape == (0, 3)


# ---------------------------------------------------------------- the term contract

TF2_TERM_FUNCS = {"ambient": ["ambient_term"], "diffuse": ["diffuse_engine", "diffuse_paper"],
                  "specular": ["specular_engine", "specular_paper"], "rim": ["rim_engine", "rim_paper"],
                  "dedicated_rim": ["dedicated_rim", "dedicated_rim_paper"]}


def _rich_case():
    rng = np.random.default_rng(7)
    m = 16
    n = rng.normal(size=(m, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    v = rng.normal(size=(m, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    s = surface(n, k_spec=12.0)
    s.v = v
    s.k_d = rng.uniform(0, 1, size=(m, 3))
    s.k_s = rng.uniform(0, 1, size=m)
    s.k_r = rng.uniform(0.2, 1, size=m)
    ls = []
    for _ in range(2):
        l = rng.normal(size=(m, 3))
        ls.append(LightSample(l=l / np.linalg.norm(l, axis=1, keepdims=True), c=rng.uniform(0, 2, size=(m, 3))))
    cube = rng.uniform(0, 1, size=(6, 3))
    return s, ls, cube


@pytest.mark.parametrize("variant", ["engine", "paper"])
@pytest.mark.parametrize("absent", sorted(TF2_TERM_FUNCS))
def test_tf2_absent_term_is_never_called(monkeypatch, variant, absent):
    tf2 = get_model("tf2")
    s, ls, cube = _rich_case()

    def boom(*a, **k):
        raise AssertionError(f"{absent} evaluated")

    for fn in TF2_TERM_FUNCS[absent]:
        monkeypatch.setattr(tf2, fn, boom)
    mat = Material(variant=variant, exponent=12.0)
    tf2.shade(s, ls, cube, Z, mat, frozenset(tf2.TERMS) - {absent})   # must not raise
    with pytest.raises(AssertionError, match="evaluated"):            # and it is called when present
        tf2.shade(s, ls, cube, Z, mat, frozenset(tf2.TERMS))


@pytest.mark.parametrize("variant", ["engine", "paper"])
def test_tf2_omitted_term_equals_zero_weight_bitwise(variant):
    tf2 = get_model("tf2")
    s, ls, cube = _rich_case()
    full = frozenset(tf2.TERMS)
    base = Material(variant=variant, exponent=12.0)
    ref = tf2.shade(s, ls, cube, Z, base, full)
    # specular: phong_boost 0 vs leaving it out
    m0 = Material(variant=variant, exponent=12.0, phong_boost=0.0)
    assert np.array_equal(tf2.shade(s, ls, cube, Z, m0, full), tf2.shade(s, ls, cube, Z, base, full - {"specular"}))
    assert tf2.terms_needed(m0, ls) == full - {"specular"}
    # dedicated rim: rim_boost 0
    m0 = Material(variant=variant, exponent=12.0, rim_boost=0.0)
    assert np.array_equal(tf2.shade(s, ls, cube, Z, m0, full),
                          tf2.shade(s, ls, cube, Z, base, full - {"dedicated_rim"}))
    # rim and dedicated rim: rim mask 0 (k_r = 0 everywhere)
    s0, _, _ = _rich_case()
    s0.k_r = np.zeros_like(s0.k_r)
    m0 = Material(variant=variant, exponent=12.0, rim_mask=0.0)
    assert np.array_equal(tf2.shade(s0, ls, cube, Z, m0, full),
                          tf2.shade(s0, ls, cube, Z, m0, tf2.terms_needed(m0, ls)))
    assert tf2.terms_needed(m0, ls) == frozenset({"ambient", "diffuse", "specular"})
    # a black cube is zero weight for both terms that read it: ambient a(n) and the dedicated rim a(v)
    assert np.array_equal(tf2.shade(s, ls, np.zeros((6, 3)), Z, base, full),
                          tf2.shade(s, ls, cube, Z, base, full - {"ambient", "dedicated_rim"}))
    # specular mask 0: k_s = 0
    s0, _, _ = _rich_case()
    s0.k_s = np.zeros_like(s0.k_s)
    m0 = Material(variant=variant, exponent=12.0, specular_mask=0.0)
    assert np.array_equal(tf2.shade(s0, ls, cube, Z, m0, full),
                          tf2.shade(s0, ls, cube, Z, m0, tf2.terms_needed(m0, ls)))
    # the full evaluation is not trivially equal to the reduced ones
    assert not np.array_equal(ref, tf2.shade(s, ls, cube, Z, base, full - {"specular"}))
    assert not np.array_equal(ref, tf2.shade(s, ls, cube, Z, base, full - {"rim"}))


def test_tf2_terms_needed_rules():
    tf2 = get_model("tf2")
    ls = [light(Z)]
    full = frozenset(tf2.TERMS)
    assert tf2.terms_needed(Material(), ls) == full
    assert tf2.terms_needed(Material(phong=False), ls) == full - {"specular"}
    assert tf2.terms_needed(Material(specular_mask=0.0), ls) == full - {"specular"}
    # a texture overrides the constant beside it
    assert tf2.terms_needed(Material(specular_mask=0.0, specular_mask_texture=np.ones((2, 2, 1))), ls) == full
    assert tf2.terms_needed(Material(specular_mask=1.0, specular_mask_texture=np.zeros((2, 2, 1))), ls) \
        == full - {"specular"}
    assert tf2.terms_needed(Material(specular_mask=1.0, specular_mask_texture=np.ones((2, 2, 1))), ls) == full
    assert tf2.terms_needed(Material(rim=False), ls) == full - {"rim", "dedicated_rim"}
    assert tf2.terms_needed(Material(rim_mask=0.0), ls) == full - {"rim", "dedicated_rim"}
    assert tf2.terms_needed(Material(rim_boost=0.0), ls) == full - {"dedicated_rim"}
    assert tf2.terms_needed(Material(), []) == frozenset({"ambient", "dedicated_rim"})
    assert tf2.terms_needed(Material(), [light(Z, c=(0, 0, 0))]) == frozenset({"ambient", "dedicated_rim"})


@pytest.mark.parametrize("name, absent, funcs", [("lambert", "ambient", ["ambient_term"]),
                                                 ("lambert", "diffuse", ["diffuse_lambert"]),
                                                 ("half_lambert", "diffuse", ["diffuse_half_lambert"]),
                                                 ("lake", "specular", ["specular_lake"]),
                                                 ("lake", "diffuse", ["diffuse_lake"]),
                                                 ("gooch", "diffuse", ["diffuse_gooch"]),
                                                 ("xtoon", "diffuse", ["diffuse_xtoon"])])
def test_simple_models_absent_term_is_never_called(monkeypatch, name, absent, funcs):
    model = get_model(name)
    s, ls, cube = _rich_case()

    def boom(*a, **k):
        raise AssertionError(f"{absent} evaluated")

    for fn in funcs:
        monkeypatch.setattr(model, fn, boom)
    model.shade(s, ls, cube, Z, Material(model=name), frozenset(model.TERMS) - {absent})
    with pytest.raises(AssertionError, match="evaluated"):
        model.shade(s, ls, cube, Z, Material(model=name), frozenset(model.TERMS))


def test_simple_models_omitted_term_equals_zero_weight():
    s, ls, cube = _rich_case()
    for name in ("lambert", "half_lambert"):
        model = get_model(name)
        assert np.array_equal(model.shade(s, ls, np.zeros((6, 3)), Z, Material(model=name), model.TERMS),
                              model.shade(s, ls, cube, Z, Material(model=name), frozenset({"diffuse"})))
    lk = get_model("lake")
    m0 = Material(model="lake", params={"specular_amount": 0.0})
    assert lk.terms_needed(m0, ls) == frozenset({"diffuse"})
    assert np.array_equal(lk.shade(s, ls, cube, Z, m0, lk.TERMS),
                          lk.shade(s, ls, cube, Z, Material(model="lake"), frozenset({"diffuse"})))
    assert lk.terms_needed(Material(model="lake"), ls) == frozenset(lk.TERMS)
    assert lk.terms_needed(Material(model="lake", phong=False), ls) == frozenset({"diffuse"})


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("variant", ["engine", "paper"])
def test_tf2_shared_view_and_light_directions_give_the_same_bits(variant, dtype):
    """Surface.view_dir and LightSample.direction (what an orthographic camera and a directional
    light share over all samples) are a shortcut, not an approximation: every bit as without them."""
    import dataclasses
    tf2 = get_model("tf2")
    s, ls, cube = _rich_case()
    rng = np.random.default_rng(3)
    v = np.asarray((0.3, -0.2, 0.93), dtype) / np.linalg.norm((0.3, -0.2, 0.93))
    d = rng.normal(size=3)
    d = (d / np.linalg.norm(d)).astype(dtype)
    s = dataclasses.replace(s, **{f.name: np.asarray(getattr(s, f.name), dtype) for f in dataclasses.fields(s)
                                  if isinstance(getattr(s, f.name), np.ndarray)})
    s.v = np.tile(v, (len(s.n), 1))
    lights = [LightSample(l=np.tile(d, (len(s.n), 1)), c=ls[0].c.astype(dtype)),
              LightSample(l=ls[1].l.astype(dtype), c=ls[1].c.astype(dtype))]        # a point-like light
    hinted_s = dataclasses.replace(s, view_dir=v)
    hinted_l = [dataclasses.replace(lights[0], direction=d), lights[1]]
    mat = Material(variant=variant, exponent=12.0, rim_boost=1.5)
    plain = tf2.shade(s, lights, cube, Z, mat, frozenset(tf2.TERMS))
    for surf, lts in ((hinted_s, lights), (s, hinted_l), (hinted_s, hinted_l)):
        out = tf2.shade(surf, lts, cube, Z, mat, frozenset(tf2.TERMS))
        assert out.dtype == dtype
        assert np.array_equal(out, plain)
