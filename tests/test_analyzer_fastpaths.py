"""The faster array paths of the analyzers (in bands, rim, shadow_hue, team and value_gradient)
give exactly the values of the plain numpy expressions they stand for, which these tests
compute independently (fancy indexing, np.isin, scipy.stats, np.all over the channel axis) on
small random frames, hard cases included."""
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from readkit.analyzers import bands, rim, shadow_hue, team
from readkit.analyzers.base import Frame
from readkit.analyzers.value_gradient import average_ranks, rank_correlation


def _frame(seed=0, h=12, w=10, nan=True):
    rng = np.random.default_rng(seed)
    rgb = rng.random((h, w, 3)) * 1.2 - 0.1
    alpha = rng.random((h, w))
    if nan:
        rgb[1, 2, 1] = np.nan
        rgb[3, 3, 0] = np.inf
        alpha[0, 0] = np.nan
    return Frame(rgb=rgb, alpha=alpha, labels=rng.integers(-1, 4, (h, w)), label_names=["a", "b", "c", "d"],
                 roles={"x": ["b", "d"]}, aovs={"normal": rng.random((h, w, 3)) * 2 - 1,
                                                 "ndotl": rng.random((h, w, 2)) * 2 - 1})


def test_rows_helpers_match_fancy_indexing():
    rng = np.random.default_rng(1)
    a = rng.random((50, 3))
    idx = np.array([4, 0, 49, 4, 17])
    np.testing.assert_array_equal(bands.take_rows(a, idx), a[idx])
    out, ref = np.zeros((50, 3)), np.zeros((50, 3))
    bands.put_rows(out, idx[:3], a[:3])
    ref[idx[:3]] = a[:3]
    np.testing.assert_array_equal(out, ref)
    strided = np.zeros((50, 6))[:, ::2]                 # not C-contiguous: plain assignment
    bands.put_rows(strided, idx[:3], a[:3])
    np.testing.assert_array_equal(strided, ref)


def test_figure_mask_and_finite_rows_as_written_out():
    f = _frame(2)
    expected = (np.nan_to_num(f.alpha, nan=0.0) >= 0.5) & np.all(np.isfinite(f.rgb), axis=-1)
    np.testing.assert_array_equal(bands.figure_mask(f), expected)
    f32 = Frame(rgb=f.rgb.astype(np.float32), alpha=f.alpha.astype(np.float32))
    np.testing.assert_array_equal(bands.figure_mask(f32), expected)
    assert not bands.figure_mask(f)[0, 0] and not bands.figure_mask(f)[1, 2]   # NaN alpha, NaN colour


def test_role_mask_is_isin():
    f = _frame(3)
    for role, ids in (("x", [1, 3]), ("c", [2]), ("none", [])):
        np.testing.assert_array_equal(f.role_mask(role), np.isin(f.labels, ids) & (f.alpha >= 0.5))


def test_half_resolution_is_shared_until_the_frame_changes():
    f = _frame(4)
    h1 = bands.half_resolution(f)
    assert bands.half_resolution(f) is h1                # the same object: colours converted once
    # top-left block of the red channel, by hand from the four pixels
    r = f.rgb[:2, :2, 0]
    assert h1.rgb[0, 0, 0] == 0.25 * (r[0, 0] + r[1, 0] + r[0, 1] + r[1, 1])
    f.rgb[0, 0, 0] = 7.0                                 # edited in place: halved again
    h2 = bands.half_resolution(f)
    assert h2 is not h1 and h2.rgb[0, 0, 0] == 0.25 * (7.0 + r[1, 0] + r[0, 1] + r[1, 1])
    f.labels = np.zeros_like(f.labels)                   # a field replaced
    h3 = bands.half_resolution(f)
    assert h3 is not h2 and np.all(h3.labels == 0)
    f.roles = {"x": ["a"]}
    assert bands.half_resolution(f).roles == {"x": ["a"]}
    # inf colour: the box mean of nan_to_num (max float), as before
    assert h1.rgb[1, 1, 0] == pytest.approx(0.25 * np.finfo(float).max, rel=1e-12)


def test_clean_fast_paths_keep_types():
    src = {"a": 1.5, "b": float("nan"), "c": [np.float32(2.0), np.int64(3), True, None, "s"],
           3: {"d": np.array([1.0, np.inf])}, "e": (np.bool_(False),)}
    out = bands.clean(src)
    assert out == {"a": 1.5, "b": None, "c": [2.0, 3, True, None, "s"], "3": {"d": [1.0, None]}, "e": [False]}
    assert type(out["c"][0]) is float and type(out["c"][1]) is int and type(out["e"][0]) is bool


@settings(max_examples=60, deadline=None, derandomize=True)
@given(xs=st.lists(st.sampled_from([0.0, -0.0, 1.0, 2.5, 2.5, 3.0, 1e-9, -4.0]), min_size=3, max_size=30),
       seed=st.integers(0, 1000))
def test_ranks_and_spearman_match_scipy(xs, seed):
    from scipy.stats import rankdata, spearmanr

    x = np.array(xs)
    np.testing.assert_array_equal(average_ranks(x), rankdata(x))
    y = np.random.default_rng(seed).permutation(len(x)).astype(float)
    y[::3] = y[0]                                        # ties in the values too
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = float(spearmanr(x, y).statistic)
    got = rank_correlation(x, y)
    if np.ptp(x) == 0 or np.ptp(y) < 1e-9 or not np.isfinite(ref):
        assert got is None
    else:
        assert got == ref                                # bit for bit: the same corrcoef call


def test_rank_correlation_known_answers():
    assert rank_correlation([0, 1, 2, 3], [1, 2, 3, 4]) == pytest.approx(1.0)
    assert rank_correlation([0, 1, 2, 3], [4, 3, 2, 1]) == pytest.approx(-1.0)
    # ranks (1, 2, 3) vs (1, 3, 2): Pearson of the ranks = 0.5 (by hand: cov 0.5 / var 1)
    assert rank_correlation([0, 1, 2], [10, 30, 20]) == pytest.approx(0.5)
    assert rank_correlation([0, 1, 2], [1, 1, 1]) is None
    assert rank_correlation([0, 1, 2], [1, np.nan, 2]) is None


def test_bin_means_and_bin_stats_equal_boolean_selection():
    rng = np.random.default_rng(5)
    v = rng.random(200)
    idx = rng.integers(0, 12, 200)
    idx[idx == 7] = 6                                    # an empty bin
    expected = [float(v[idx == i].mean()) if np.any(idx == i) else None for i in range(12)]
    assert rim.bin_means(v, idx, 12) == expected
    jab = rng.random((200, 3)) * [100, 40, 40] - [0, 20, 20]
    res = rng.random((200, 2)) * 4 - 2
    n = rng.random(200) * 2 - 1
    got = shadow_hue.bin_stats(jab, jab[::-1].copy(), res, n, "cam16ucs")
    edges = np.linspace(-1, 1, 9)
    b = np.clip(np.digitize(n, edges) - 1, 0, 7)
    assert len(got) == 8
    full = 0
    for i, row in enumerate(got):
        sel = b == i
        assert row["n"] == int(sel.sum())
        if sel.sum() >= shadow_hue.MIN_BIN:
            assert row == {"center": row["center"], "n": row["n"],
                           **shadow_hue._pool_stats(jab[sel], jab[::-1][sel], res[sel], "cam16ucs")}
            full += 1
    assert full, "no bin held MIN_BIN pixels: the pooled statistics were never compared"


def test_outward_up_at_is_outward_up_on_those_pixels():
    f = _frame(6, 16, 14, nan=False)
    mask = f.alpha >= 0.3
    at = mask & (np.arange(16)[:, None] % 2 == 0)
    for fr in (f, Frame(rgb=f.rgb, alpha=f.alpha)):       # with the normal AOV and from the mask
        up, angle, src = rim.outward_up(fr, mask)
        up2, angle2, src2 = rim.outward_up_at(fr, mask, at)
        np.testing.assert_array_equal(up2, up[at])
        np.testing.assert_array_equal(angle2, angle[at])
        assert src2 == src


def test_darkened_and_cvd_pairs_as_written_out():
    rng = np.random.default_rng(7)
    alb, shaded = rng.random((30, 3)), rng.random((30, 3)) * 0.5
    alb[0] = 0.0                                         # Y(albedo) = 0: scale 0
    from readkit.colour import luminance

    ya, ys = luminance(alb), luminance(shaded)
    s = np.where(ya > 1e-12, ys / np.maximum(ya, 1e-12), 0.0)
    np.testing.assert_array_equal(shadow_hue.darkened(alb, shaded), np.clip(alb, 0, None) * s[:, None])
    a, b = np.array([0.6, 0.1, 0.05]), np.array([0.05, 0.2, 0.7])
    pairs = team.cvd_pairs(a, b)
    expected = [(team._cvd(a, k, sv), team._cvd(b, k, sv)) for k in team.CVD_KINDS for sv in team.CVD_SEVERITIES]
    assert len(pairs) == len(team.CVD_VARIANTS) == 6
    for (x, y), (ex, ey) in zip(pairs, expected):
        np.testing.assert_array_equal(x, ex)
        np.testing.assert_array_equal(y, ey)
    pairs[0][0][:] = -1.0                                # the kept copy is not the caller's
    np.testing.assert_array_equal(team.cvd_pairs(a, b)[0][0], expected[0][0])


def test_downsample_frame_as_written_out():
    f = _frame(8, 8, 8)
    out = team.downsample_frame(f, 2)
    rgb = f.rgb
    ok = np.all(np.isfinite(rgb), axis=-1) & np.isfinite(f.alpha)
    a = np.where(ok, np.clip(np.nan_to_num(f.alpha), 0.0, 1.0), 0.0)
    pm = np.where(ok[..., None], np.nan_to_num(rgb) * a[..., None], 0.0)
    a_sum = a.reshape(4, 2, 4, 2).sum(axis=(1, 3))
    pm_sum = pm.reshape(4, 2, 4, 2, 3).sum(axis=(1, 3))
    np.testing.assert_array_equal(out.rgb, np.where(a_sum[..., None] > 0,
                                                    pm_sum / np.maximum(a_sum, 1e-12)[..., None], 0.0))
    np.testing.assert_array_equal(out.alpha, a_sum / 4)
