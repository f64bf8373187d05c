"""readkit.analyzers.bands.perceptual_pixels: the per-array cache that lets the analyzers share one
colour conversion of each pixel.

Each result is checked against a direct readkit.colour.to_perceptual call on the same pixels, which
is the definition; the cache must never change a value, and must notice arrays edited in place."""
import gc

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from readkit.analyzers import bands
from readkit.analyzers.bands import perceptual_on_mask, perceptual_pixels
from readkit.colour import to_perceptual


def _img(seed=0, h=16, w=12):
    return np.random.default_rng(seed).random((h, w, 3))


def test_equals_direct_conversion_and_converts_each_pixel_once(monkeypatch):
    rgb = _img()
    m1 = np.zeros(rgb.shape[:2], bool)
    m1[2:10, 3:9] = True
    m2 = np.zeros_like(m1)
    m2[5:14, 1:5] = True                           # overlaps m1 in rows 5-9, columns 3-4
    calls = []
    real = bands.to_perceptual
    monkeypatch.setattr(bands, "to_perceptual", lambda x, s: calls.append(len(x)) or real(x, s))
    np.testing.assert_array_equal(perceptual_pixels(rgb, m1, "cam16ucs"), to_perceptual(rgb[m1]))
    np.testing.assert_array_equal(perceptual_pixels(rgb, m2, "cam16ucs"), to_perceptual(rgb[m2]))
    np.testing.assert_array_equal(perceptual_pixels(rgb, m1 & m2, "cam16ucs"), to_perceptual(rgb[m1 & m2]))
    # 48 pixels, then the 36 of m2 not in m1 (9 rows x 4 columns = 36, minus the 5 x 2 overlap = 26)
    assert calls == [48, 26]
    np.testing.assert_array_equal(perceptual_pixels(rgb, m1, "oklab"), to_perceptual(rgb[m1], "oklab"))
    assert calls == [48, 26, 48]                   # another space is another conversion


def test_in_place_edit_is_converted_again():
    rgb = _img(1)
    m = np.ones(rgb.shape[:2], bool)
    before = perceptual_pixels(rgb, m, "cam16ucs")
    rgb[3, 4] = (1.0, 0.0, 0.0)
    rgb[0, 0] = np.nan
    after = perceptual_pixels(rgb, m, "cam16ucs")
    np.testing.assert_array_equal(after, to_perceptual(rgb[m]))
    assert not np.array_equal(after[3 * 12 + 4], before[3 * 12 + 4])
    np.testing.assert_array_equal(after[0], to_perceptual(np.zeros(3)))  # NaN pixel: black, as to_perceptual
    np.testing.assert_array_equal(perceptual_pixels(rgb, m, "cam16ucs"), after)   # NaN == NaN: cached


def test_float32_lists_and_other_shapes():
    rgb32 = _img(2).astype(np.float32)
    m = np.random.default_rng(3).random(rgb32.shape[:2]) < 0.4
    np.testing.assert_array_equal(perceptual_pixels(rgb32, m, "cielab"), to_perceptual(rgb32[m], "cielab"))
    as_list = _img(4, 2, 2).tolist()               # not weakly referenceable: converted, not cached
    m2 = np.array([[True, False], [True, True]])
    np.testing.assert_array_equal(perceptual_pixels(as_list, m2, "cam16ucs"),
                                  to_perceptual(np.asarray(as_list)[m2]))
    empty = perceptual_pixels(_img(5), np.zeros((16, 12), bool), "cam16ucs")
    assert empty.shape == (0, 3)
    with pytest.raises(ValueError, match="colour space 'xyz'"):
        perceptual_pixels(_img(5), np.ones((16, 12), bool), "xyz")


def test_cache_entry_dies_with_the_array():
    rgb = _img(6)
    perceptual_pixels(rgb, np.ones(rgb.shape[:2], bool), "cam16ucs")
    key = id(rgb)
    assert key in bands._CONVERTED
    del rgb
    gc.collect()
    assert key not in bands._CONVERTED


def test_perceptual_on_mask_zero_outside():
    rgb = _img(7)
    m = np.zeros(rgb.shape[:2], bool)
    m[4:8, 4:8] = True
    out = perceptual_on_mask(rgb, m, "cam16ucs")
    np.testing.assert_array_equal(out[m], to_perceptual(rgb[m]))
    assert np.all(out[~m] == 0.0)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(seeds=st.lists(st.integers(0, 2 ** 16), min_size=1, max_size=5),
       spaces=st.lists(st.sampled_from(["cam16ucs", "oklab", "cielab"]), min_size=5, max_size=5),
       edit=st.booleans())
def test_any_sequence_of_masks_matches_direct(seeds, spaces, edit):
    rgb = _img(seeds[0], 8, 8) * 1.5 - 0.2         # negatives and HDR values too
    for i, (seed, space) in enumerate(zip(seeds, spaces)):
        m = np.random.default_rng(seed + 1).random((8, 8)) < 0.5
        if edit and i == 1:
            rgb[m] = 0.25
        np.testing.assert_array_equal(perceptual_pixels(rgb, m, space), to_perceptual(rgb[m], space))


def test_perceptual_image_is_to_perceptual_of_the_image_converted_once(monkeypatch):
    # bands.perceptual_image (environment screenshots): to_perceptual of the whole (H,W,3) image bit
    # for bit, one conversion for the image however often it is asked for, a new one after an edit
    from readkit.analyzers.bands import perceptual_image

    rgb = _img(8, 9, 7)
    rgb[0, 0] = 0.0                                # black (NaN inside CAM16, 0 out of to_perceptual)
    calls = []
    real, real_few = bands.to_perceptual, bands.to_perceptual_few
    monkeypatch.setattr(bands, "to_perceptual", lambda x, s: calls.append(len(x)) or real(x, s))
    # a screenshot goes through the distinct-colour conversion (the same values)
    monkeypatch.setattr(bands, "to_perceptual_few", lambda x, s: calls.append(len(x)) or real_few(x, s))
    for _ in range(3):
        np.testing.assert_array_equal(perceptual_image(rgb, "cam16ucs"), to_perceptual(rgb))
    assert calls == [63]
    rgb[4, 2] = (0.9, 0.1, 0.0)
    np.testing.assert_array_equal(perceptual_image(rgb, "cam16ucs"), to_perceptual(rgb))
    assert calls == [63, 1]
    flat = rgb.reshape(-1, 3)                      # not an image: converted directly
    np.testing.assert_array_equal(perceptual_image(flat, "oklab"), to_perceptual(flat, "oklab"))


def test_few_colours_gives_the_same_bits_for_paint():
    # the albedo AOV's paint: a few flat colours, each converted once (few_colours=True), the same
    # bits as converting every pixel
    rng = np.random.default_rng(11)
    paints = rng.random((5, 3))
    albedo = paints[rng.integers(0, 5, (20, 16))]
    mask = rng.random((20, 16)) > 0.3
    want = to_perceptual(albedo[mask])
    got = bands.perceptual_pixels(albedo, mask, "cam16ucs", few_colours=True)
    assert got.tobytes() == want.tobytes()
    again = bands.perceptual_pixels(albedo, mask, "cam16ucs")       # cached from the first call
    assert again.tobytes() == want.tobytes()
