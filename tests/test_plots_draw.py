"""readkit.report.plots draws its line and bar plots with Pillow (drawing them with matplotlib took a
fifth of the audit). Known answers: tick values and labels, and where bars and lines land in pixels,
computed by hand from the figure geometry (320 x 208 CSS px; axes from x 0.17 to 0.97 of the width and
from 0.12 to 0.80 of the height, y measured down). The PNGs hold DENSITY pixels per CSS pixel; `decode`
box-averages them back to CSS pixels, where the hand computations are made."""
import base64
import io

import numpy as np
import pytest
from PIL import Image

from readkit.report.plots import DENSITY, nice_ticks, plot_uri, series_plot_uri, tick_label


def decode(uri):
    assert uri.startswith("data:image/webp;base64,")             # lossless WebP (exact pixels)
    img = Image.open(io.BytesIO(base64.b64decode(uri.split(",", 1)[1]))).convert("RGB")
    assert img.size[0] % DENSITY == 0 and img.size[1] % DENSITY == 0
    return np.asarray(img.reduce(DENSITY)).astype(int)


def near(img, rgb, tol=40):
    return np.all(np.abs(img - np.asarray(rgb)) <= tol, axis=-1)


@pytest.mark.parametrize("lo, hi, want", [
    (0.0, 42.0, [0.0, 10.0, 20.0, 30.0, 40.0]),
    (0.0, 1.0, [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]),
    (-1.1, 1.1, [-1.0, -0.5, 0.0, 0.5, 1.0]),
    (-2.6, 11.4, [-2.5, 0.0, 2.5, 5.0, 7.5, 10.0]),
    (30.0, 31.0, [30.0, 30.2, 30.4, 30.6, 30.8, 31.0]),
])
def test_nice_ticks(lo, hi, want):
    assert nice_ticks(lo, hi) == pytest.approx(want)


def test_tick_labels_show_the_step_and_a_real_minus():
    ticks = [-2.5, 0.0, 2.5, 5.0]
    assert [tick_label(t, ticks) for t in ticks] == ["\u22122.5", "0.0", "2.5", "5.0"]
    ticks = [0.0, 10.0, 20.0]
    assert [tick_label(t, ticks) for t in ticks] == ["0", "10", "20"]
    assert tick_label(-0.0, [-0.5, 0.0]) == "0.0"
    assert tick_label(0.75, [0.5, 0.75, 1.0]) == "0.75"


def test_a_bar_reaches_its_value():
    # one bar of 10: y range 0 .. 10.5 (5 % margin above, none below 0); axes rows 24.96 .. 166.4,
    # so the bar's top is at 166.4 - 10 / 10.5 * 141.44 = 31.7 and its centre column at 182.4
    img = decode(plot_uri({"x": ["a"], "y": [10.0], "xlabel": "x", "ylabel": "y"}))
    assert img.shape == (208, 320, 3)
    blue = near(img, (31, 119, 180))
    col = blue[:, 182]
    assert col[34:164].all()
    assert not col[:30].any() and not col[168:].any()
    rows = np.flatnonzero(col)
    assert rows.min() == pytest.approx(31.7, abs=1.5)


def greenish(img):
    """Pixels where a pure green line (antialiased over white or grey) was drawn."""
    return (img[..., 1] - img[..., 0] > 80) & (img[..., 1] - img[..., 2] > 80)


def test_lines_have_gaps_at_missing_values():
    # x 0..4 with 5 % margins: xlim -0.2 .. 4.2 over columns 54.4 .. 310.4, column(x) = 54.4 + (x + 0.2) / 4.4 * 256:
    # x = 0.5 -> 95.1 and x = 3.5 -> 269.7 are drawn; the missing y at x = 2 leaves x = 1.5 (153.3) and
    # x = 2.5 (211.5) empty
    uri = series_plot_uri([("", [0, 1, 2, 3, 4], [0.0, 1.0, None, 1.0, 0.0], {"color": "#00ff00", "marker": None})],
                          "x", "y")
    g = greenish(decode(uri))
    assert g[25:166, 94:97].any() and g[25:166, 268:272].any()
    assert not g[:, 150:157].any() and not g[:, 208:215].any()


def test_dashed_lines_are_dashed_and_solid_lines_are_not():
    def on_fraction(style):
        uri = series_plot_uri([("", [0, 1], [5.0, 5.0], {"color": "#00ff00", "marker": None, "linestyle": style})],
                              "x", "y")
        g = greenish(decode(uri))
        row = np.flatnonzero(g[25:166].any(axis=1))[0] + 25 + 1     # the line's middle row
        return g[row - 1:row + 2, 70:300].any(axis=0).mean()
    assert on_fraction("-") >= 0.98
    assert on_fraction("--") == pytest.approx(3.7 / 5.3, abs=0.1)   # matplotlib's dash: 3.7 on, 1.6 off


def test_same_input_same_bytes_and_wide_figure_for_many_lines():
    s = [(f"s{i}", [0, 1, 2], [i, i + 1.0, i + 0.5]) for i in range(3)]
    a, b = series_plot_uri(s, "x", "y", title="t"), series_plot_uri(list(s), "x", "y", title="t")
    assert a == b
    assert decode(a).shape == (208, 400, 3)
    assert decode(series_plot_uri(s[:2], "x", "y")).shape == (208, 320, 3)


def reddish(img):
    """Pixels where the thin threshold line (#c5221f, antialiased over white) was drawn."""
    return (img[..., 0] - img[..., 1] > 60) & (img[..., 0] - img[..., 2] > 60)


def test_a_threshold_is_a_dashed_red_line_inside_the_range():
    # a bar of 10 and a threshold of 20: y range 0 .. 21 (the threshold counts as data), so the line is
    # at row 166.4 - 20 / 21 * 141.44 = 31.7 and the bar's top at 166.4 - 10 / 21 * 141.44 = 99.0
    img = decode(plot_uri({"x": ["a"], "y": [10.0], "xlabel": "x", "ylabel": "y", "threshold": 20.0}))
    red = reddish(img)
    rows = np.flatnonzero(red[:, 60:300].sum(axis=1) > 20)
    assert rows.size and rows.mean() == pytest.approx(31.7, abs=1.5)
    assert 0.5 < red[rows[0]:rows[-1] + 1, 60:300].any(axis=0).mean() < 0.9     # dashed, not solid
    blue = np.flatnonzero(near(img, (31, 119, 180))[:, 182])
    assert blue.min() == pytest.approx(99.0, abs=1.5)
    # overlaid lines: the same red line, and none without a threshold
    lines = [("", [0, 1], [1.0, 2.0], {"color": "#00ff00", "marker": None})]
    assert reddish(decode(series_plot_uri(lines, "x", "y", threshold=1.5))).sum() > 100
    assert reddish(decode(series_plot_uri(lines, "x", "y"))).sum() == 0
