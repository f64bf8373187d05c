"""readkit.colour.to_perceptual("cam16ucs") in the right scale: against an independent colour-science
path (XYZ_to_CAM16 on the 0–100 scale, then JMh_CAM16_to_CAM16UCS) and known values."""
import numpy as np
from cam16_reference import cam16ucs
from hypothesis import given, settings, strategies as st

from readkit.colour import to_perceptual


def test_matches_the_independent_path_on_many_colours():
    rng = np.random.default_rng(7)
    rgb = np.concatenate([rng.random((2000, 3)), rng.random((200, 3)) * 20.0, np.eye(3), np.zeros((1, 3)),
                          np.ones((1, 3)), [[1e-12, 0.0, 0.0]]])
    np.testing.assert_allclose(to_perceptual(rgb), cam16ucs(rgb), rtol=1e-9, atol=1e-9)


def test_known_values():
    # white: J' = 100, neutral; black: J' = 0; 18 % grey: J' 52.28 with Y_w = 100 against Y_b = 20
    # (64.68 would mean the white went in at Y_w = 10,000: the scale-1-vs-100 trap of ANALYZERS.md)
    out = to_perceptual(np.array([[1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [0.18, 0.18, 0.18]]))
    np.testing.assert_allclose(out[0], [100.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(out[1], [0.0, 0.0, 0.0], atol=1e-9)
    assert abs(out[2, 0] - 52.28) < 0.01 and np.hypot(*out[2, 1:]) < 1e-6
    assert to_perceptual(np.zeros((0, 3))).shape == (0, 3)
    assert to_perceptual(np.zeros((2, 4, 3))).shape == (2, 4, 3)
    np.testing.assert_array_equal(to_perceptual(np.array([np.nan, np.nan, np.nan])), to_perceptual(np.zeros(3)))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.lists(st.tuples(*[st.floats(0.0, 4.0, allow_nan=False)] * 3), min_size=1, max_size=20))
def test_any_colours_match_the_independent_path(colours):
    rgb = np.array(colours, float)
    np.testing.assert_allclose(to_perceptual(rgb), cam16ucs(rgb), rtol=1e-9, atol=1e-9)
