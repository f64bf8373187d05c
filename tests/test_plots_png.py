"""readkit.report.plots speed paths: dashed-line pieces drawn through Pillow's core call give the pixels of
ImageDraw.line, rotated labels are drawn once, and the PNGs written by hand are lossless."""
import base64
import io

import numpy as np
import pytest
from PIL import Image, ImageDraw

from readkit.report import plots


def _decode(uri: str) -> np.ndarray:
    assert uri.startswith("data:image/png;base64,")
    return np.asarray(Image.open(io.BytesIO(base64.b64decode(uri.split(",", 1)[1]))))


def test_segment_drawer_draws_what_imagedraw_line_draws():
    cv = plots._Canvas((1.0, 1.0))
    ref = Image.new("RGB", cv.img.size, "white")
    ref_draw = ImageDraw.Draw(ref)
    pieces = [[(3.5, 4.25), (60.0, 30.5)], [(10, 70), (11, 71)], [(70.2, 5.0), (20.0, 65.7)]]
    for colour, width in (("#1f77b4", 4), ("red", 1), ((10, 200, 30), 7)):
        draw = cv._segment_drawer(colour, width)
        for p in pieces:
            draw(p)
            ref_draw.line(p, fill=colour, width=width)
    np.testing.assert_array_equal(np.asarray(cv.img), np.asarray(ref))
    assert np.asarray(ref).min() < 255                    # something was drawn


def test_dashed_line_matches_a_piecewise_imagedraw_reference():
    cv = plots._Canvas((1.0, 1.0))
    cv.line([(5, 5), (70, 40), (10, 75)], "#d62728", 1.1, "--")
    # the same dash walk written out with ImageDraw.line per piece (3.7 on, 1.6 off, in line widths)
    ref = Image.new("RGB", cv.img.size, "white")
    d = ImageDraw.Draw(ref)
    s, w_px = cv.s, plots.pt_px(1.1)
    pts = [(x * s, y * s) for x, y in [(5, 5), (70, 40), (10, 75)]]
    pattern = [3.7 * w_px * s, 1.6 * w_px * s]
    width = max(1, round(w_px * s))
    i, left, on = 0, pattern[0], True
    for (xa, ya), (xb, yb) in zip(pts[:-1], pts[1:]):
        seg = float(np.hypot(xb - xa, yb - ya))
        pos = 0.0
        while pos < seg:
            step = min(left, seg - pos)
            if on:
                t0, t1 = pos / seg, (pos + step) / seg
                d.line([(xa + (xb - xa) * t0, ya + (yb - ya) * t0), (xa + (xb - xa) * t1, ya + (yb - ya) * t1)],
                       fill="#d62728", width=width)
            pos += step
            left -= step
            if left <= 1e-9:
                i = (i + 1) % 2
                left, on = pattern[i], not on
    np.testing.assert_array_equal(np.asarray(cv.img), np.asarray(ref))


def test_png_is_lossless_at_the_fast_level():
    assert 1 <= plots.PNG_COMPRESS_LEVEL <= 9
    rng = np.random.default_rng(0)
    rgba = rng.integers(0, 256, (37, 23, 4), dtype=np.uint8)
    np.testing.assert_array_equal(_decode(plots.image_uri(rgba)), rgba)
    mask = rng.random((20, 30)) < 0.5
    np.testing.assert_array_equal(_decode(plots.image_uri(mask)), mask.astype(np.uint8) * 255)
    uri = plots.plot_uri({"x": [0, 1, 2, 3], "y": [1.0, 3.0, 2.0, 4.0], "xlabel": "x", "ylabel": "y"})
    img = np.asarray(Image.open(io.BytesIO(base64.b64decode(uri.split(",", 1)[1]))).convert("RGB"))
    assert img.shape == (208 * plots.DENSITY, 320 * plots.DENSITY, 3)            # 2 px per CSS px
    assert img.min() < 100 and img.max() == 255                                   # dark line on white


def test_png_bytes_structure_and_modes():
    import struct
    import zlib

    rng = np.random.default_rng(1)
    for shape, mode in (((5, 7), "L"), ((3, 4, 3), "RGB"), ((1, 1, 4), "RGBA")):
        a = rng.integers(0, 256, shape, dtype=np.uint8)
        data = plots.png_bytes(a)
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR" and data.endswith(b"IEND\xaeB`\x82")
        w, h, depth, colour_type = struct.unpack(">IIBB", data[16:26])
        assert (h, w, depth, colour_type) == (shape[0], shape[1], 8, {"L": 0, "RGB": 2, "RGBA": 6}[mode])
        # IDAT by hand: each row is filter byte 0 followed by the row's bytes
        n = struct.unpack(">I", data[33:37])[0]
        assert data[37:41] == b"IDAT"
        raw = zlib.decompress(data[41:41 + n])
        row = a.reshape(shape[0], -1)
        assert raw == b"".join(b"\x00" + r.tobytes() for r in row)
        im = Image.open(io.BytesIO(data))
        assert im.mode == mode
        np.testing.assert_array_equal(np.asarray(im), a)
        assert plots.png_bytes(a) == data                    # deterministic
    with pytest.raises(ValueError, match="png_bytes"):
        plots.png_bytes(np.zeros((4, 4, 2), np.uint8))
    with pytest.raises(ValueError, match="png_bytes"):
        plots.png_bytes(np.zeros((4, 4), np.float32))


def test_rotated_text_is_the_rotated_tile_pasted():
    cv = plots._Canvas((1.0, 1.0))
    for _ in range(2):                                   # the second time from the kept tile
        cv.text(40.0, 40.0, "J' by height", angle=90.0, fill="#1f77b4")
    # written out: the tile drawn at its own origin, rotated bicubic, pasted centred ("mm")
    ref = Image.new("RGB", cv.img.size, "white")
    font = plots._font(max(1, round(plots.pt_px(plots.TEXT_PT) * cv.s)))
    l, t, r, b = ImageDraw.Draw(Image.new("L", (1, 1))).multiline_textbbox((0, 0), "J' by height", font=font,
                                                                           align="center")
    tile = Image.new("L", (int(np.ceil(r - l)) + 2, int(np.ceil(b - t)) + 2), 0)
    ImageDraw.Draw(tile).multiline_text((1 - l, 1 - t), "J' by height", fill=255, font=font, align="center")
    rot = tile.rotate(90.0, expand=True, resample=Image.BICUBIC)
    pos = (round(40.0 * cv.s - rot.width / 2), round(40.0 * cv.s - rot.height / 2))
    for _ in range(2):
        ref.paste(Image.new("RGB", rot.size, "#1f77b4"), pos, rot)
    np.testing.assert_array_equal(np.asarray(cv.img), np.asarray(ref))
    assert rot.height > rot.width                        # upright text turned on its side


def test_plot_webp_is_lossless_and_white_stays_white():
    cv = plots._Canvas(plots.FIGSIZE_IN)
    cv.line([(20.0, 20.0), (300.0, 180.0)], "#c5221f", 1.4)
    cv.text(160.0, 100.0, "J' by height")
    want = np.asarray(plots._quantized(cv.img.reduce(plots.SUPERSAMPLE)))
    got = np.asarray(Image.open(io.BytesIO(base64.b64decode(cv.uri().split(",", 1)[1]))).convert("RGB"))
    np.testing.assert_array_equal(got, want)
    assert (got[0, 0] == 255).all() and len(np.unique(got.reshape(-1, 3), axis=0)) <= plots.PLOT_COLOURS
