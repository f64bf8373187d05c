"""readkit.colour's own CAM16-UCS (xyz_to_cam16ucs, used by to_perceptual) against the colour-science
call it replaced (issue 6 item 3: the same values, ~3x cheaper a call). The reference is computed by
colour-science here, independently of readkit's formulas."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from readkit.colour import _XYZ_W, linear_rgb_to_xyz, to_perceptual


def reference(rgb):
    import colour

    xyz = linear_rgb_to_xyz(np.asarray(rgb, float).reshape(-1, 3))
    with np.errstate(all="ignore"):
        out = colour.XYZ_to_CAM16UCS(xyz * 100.0, XYZ_w=_XYZ_W * 100.0, L_A=64.0, Y_b=20.0,
                                     surround=colour.VIEWING_CONDITIONS_CAM16["Average"],
                                     discount_illuminant=True)
    return np.nan_to_num(np.asarray(out, float), nan=0.0)


def test_matches_colour_science_on_many_colours():
    rng = np.random.default_rng(7)
    rgb = np.concatenate([rng.random((5000, 3)), rng.random((500, 3)) * 20.0, np.eye(3), np.zeros((1, 3)),
                          np.ones((1, 3)), [[1e6, 0.0, 0.0], [1e-12, 0.0, 0.0], [-0.5, 0.2, 0.1]]])
    np.testing.assert_allclose(to_perceptual(rgb), reference(rgb), rtol=1e-9, atol=1e-9)


def test_known_values():
    # white is J' = 100 and neutral; 18 % grey and the sRGB red primary as colour-science gives them
    # for these settings (written out: J' 64.6848, and 70.4493, 65.8781, 36.2127)
    out = to_perceptual(np.array([[1.0, 1.0, 1.0], [0.18, 0.18, 0.18], [1.0, 0.0, 0.0]]))
    np.testing.assert_allclose(out[0], [100.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(out[1], [64.6848327, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(out[2], [70.4493192, 65.8780882, 36.2127459], atol=1e-6)
    assert to_perceptual(np.zeros((0, 3))).shape == (0, 3)
    assert to_perceptual(np.zeros((2, 4, 3))).shape == (2, 4, 3)
    np.testing.assert_array_equal(to_perceptual(np.array([np.nan, np.nan, np.nan])), to_perceptual(np.zeros(3)))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.lists(st.tuples(*[st.floats(0.0, 4.0, allow_nan=False)] * 3), min_size=1, max_size=20))
def test_any_colours_match_colour_science(colours):
    rgb = np.array(colours, float)
    np.testing.assert_allclose(to_perceptual(rgb), reference(rgb), rtol=1e-9, atol=1e-9)
