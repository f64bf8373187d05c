"""Pictures for the HTML report as self-contained ``data:`` URIs: small line and bar plots, and arrays.

Everything here is deterministic for the same input (fixed sizes, one bundled font, no
software/date metadata in the PNG), so the same AuditResult gives the same page byte for byte.

- `plot_uri(plot)` draws one plot dict (x, y, xlabel, ylabel, optional kind="bar", y2/y2label for a
  second series on its own axis, threshold for a reference line) as a PNG data URI.
- `series_plot_uri(series, ...)` overlays several (x, y) lines (e.g. every team and view of one class).
- `image_uri(array)` encodes an evidence image: uint8 RGB/RGBA as is, bool masks as white on black,
  float maps through a colour map (signed maps diverging around 0, non-negative maps 0..max).

The plots are drawn with Pillow (`_Canvas`: axes, "nice" ticks, grid, lines with matplotlib's dash
patterns and markers, bars, legend) at SUPERSAMPLE times the size and box-reduced, which antialiases
them. They used to be matplotlib figures: ~0.1 s each, a fifth of the audit's wall time for the
example roster (benchmarks/README.md, "benchmarks/audit.py"); this takes a few milliseconds. Sizes and
margins are those of the matplotlib figures they replace (4.0 × 2.6 in at 80 dpi = 320 × 208 px).
"""
from __future__ import annotations

import importlib.util
import io
import math
import os
import struct
import textwrap
import zlib
from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from readkit.report.spool import data_uri  # a data: URI, or its handle while a large page is built (spool.py)

FIGSIZE_IN = (4.0, 2.6)         # inches; at DPI 80 → 320 × 208 px
SERIES_FIGSIZE_IN = (5.0, 2.6)  # overlays of more than two lines, legend on the right: 400 × 208 px
SMALL_LEFT_PX = 70              # left margin of a plot drawn at its own size_in (ticks and a 2-line y label)
MAX_MARKED_POINTS = 20          # lines with more points are drawn without markers
DPI = 80
SUPERSAMPLE = 3                 # drawn at 3x, box-reduced: antialiased lines and text
DENSITY = 2                     # pixels per CSS pixel of the PNG (sharp on 2x screens); shown at its CSS size
TEXT_PT = 10.0                  # tick, axis and legend text: 10 pt at DPI 80 = 11.1 CSS px (at least 11)
TITLE_PT = 10.5
PASS_COLOUR = "#0b7a36"         # the report's pass green: the good threshold
WARN_TINT = "#fdf1dc"           # the band between good and poor
FAIL_TINT = "#fbe3e1"           # beyond poor
SPAN_COLOUR = "#80868b"          # the dotted dividers between body-band spans
LINE_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#7f7f7f")
PNG_METADATA = {"Software": None}
# zlib level of every PNG (png_bytes): level 1 without row filters writes the report's ~700 images in
# under half the time of Pillow's encoder at its default level 6 for ~8 % more bytes (lossless either way)
PNG_COMPRESS_LEVEL = 1
SMALL_PNG_PX = 64 * 64          # images up to this many pixels (thumbnails, masks) get level 9: as fast, smaller
_PNG_COLOUR_TYPE = {1: 0, 3: 2, 4: 6}          # channels -> PNG colour type: grey, RGB, RGBA
GRID_COLOUR = "#dddddd"
SIGNED_CMAP = "berlin"           # signed maps: light blue, black at 0, light red (matplotlib >= 3.10)
ZERO_COLOUR = "#555555"          # the dashed y = 0 reference line
THRESHOLD_COLOUR = "#c5221f"     # the dashed threshold line (the report's "fail" red)
MINUS = "\u2212"
# matplotlib's dash patterns (on, off, ... in units of the line width)
DASHES = {"-": None, "solid": None, "--": (3.7, 1.6), "dashed": (3.7, 1.6), ":": (1.0, 1.65),
          "dotted": (1.0, 1.65), "-.": (6.4, 1.6, 1.0, 1.6), "dashdot": (6.4, 1.6, 1.0, 1.6)}


def _png_chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)


def png_bytes(img) -> bytes:
    """A PNG file (ISO/IEC 15948: signature, IHDR, one IDAT, IEND; no metadata) of a uint8 (H,W) grey,
    (H,W,3) RGB or (H,W,4) RGBA array or a Pillow image in mode L, RGB or RGBA: 8 bits per channel,
    filter type 0 on every row, zlib at PNG_COMPRESS_LEVEL. Lossless; the same bytes for the same
    pixels. Written here because Pillow's encoder spends most of its time choosing row filters."""
    a = np.asarray(img)
    if a.dtype != np.uint8 or a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (3, 4)) or a.size == 0:
        raise ValueError(f"png_bytes: expected a non-empty uint8 (H,W), (H,W,3) or (H,W,4) image, "
                         f"got {a.dtype} {a.shape}")
    h, w = a.shape[:2]
    ch = 1 if a.ndim == 2 else a.shape[2]
    raw = np.zeros((h, w * ch + 1), np.uint8)        # a leading 0 per row: filter "None"
    raw[:, 1:] = a.reshape(h, w * ch)
    ihdr = struct.pack(">IIBBBBB", w, h, 8, _PNG_COLOUR_TYPE[ch], 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + _png_chunk(b"IHDR", ihdr)
            + _png_chunk(b"IDAT", zlib.compress(raw.tobytes(), PNG_COMPRESS_LEVEL if h * w > SMALL_PNG_PX else 9))
            + _png_chunk(b"IEND", b""))


def png_bytes_uri(data: bytes) -> str:
    return data_uri("image/png", data)


PLOT_COLOURS = 16                # palette of a plot PNG (antialiased lines on white need few)


def _quantized(img: Image.Image) -> Image.Image:
    """A plot octree-quantized to PLOT_COLOURS colours, no dithering (flat areas stay flat), its
    near-white and near-black palette entries snapped to pure white and black (octree averages its
    bins: white may come out 254). Deterministic for the same pixels."""
    q = img.convert("RGB").quantize(colors=PLOT_COLOURS, method=Image.Quantize.FASTOCTREE,
                                    dither=Image.Dither.NONE)
    pal = np.asarray(q.getpalette()[:3 * PLOT_COLOURS], np.int16)
    q.putpalette(np.where(pal >= 250, 255, np.where(pal <= 5, 0, pal)).astype(np.uint8).tolist())
    return q.convert("RGB")


# lossless WebP effort: libwebp's `quality` is the compression effort when lossless (the pixels are
# exact at any setting). Measured on the example rosters' plots and masks (2026-12-24): method 4 at
# effort 75 writes the same bytes within 0.01 % (38 bytes fewer on the flawed page) in 3/4 of the
# time of effort 100; method 3 or effort 50 save a little more time for 0.4-3 % more bytes.
LOSSLESS_WEBP_METHOD = 4
LOSSLESS_WEBP_EFFORT = 75


def _lossless_webp_uri(img: Image.Image) -> str:
    buf = io.BytesIO()
    img.save(buf, format="WEBP", lossless=True, quality=LOSSLESS_WEBP_EFFORT, method=LOSSLESS_WEBP_METHOD,
             exact=True)
    return data_uri("image/webp", buf.getvalue())


WEBP_QUALITY = 60                # renders: lossy WebP (a fifth of the PNG; the figures read the same)
WEBP_METHOD = 6                  # libwebp's slowest, smallest encoding (~8 % smaller than 2 at the same quality)
NEUTRAL_RGB = (128, 128, 128)    # what a WebP picture's transparent pixels become: the page's grey behind pictures


def webp_uri(img: np.ndarray, max_px: int | None = None, quality: int = WEBP_QUALITY) -> str:
    """WebP data URI of an evidence image (see `to_uint8_image`), shrunk (Lanczos) to fit max_px,
    lossy at WEBP_QUALITY; an alpha channel is composited over NEUTRAL_RGB (the grey the report
    shows pictures on), which halves the file again. For renders and pictures where a close
    approximation reads the same; masks and gameplay-size thumbnails, whose exact pixels matter,
    stay PNG (image_uri)."""
    pil = _fitted(img, max_px)
    if pil.mode in ("RGBA", "LA"):
        bg = Image.new("RGB", pil.size, NEUTRAL_RGB)
        bg.paste(pil.convert("RGBA"), mask=pil.getchannel("A"))
        pil = bg
    buf = io.BytesIO()
    pil.save(buf, format="WEBP", quality=quality, method=WEBP_METHOD)
    return data_uri("image/webp", buf.getvalue())


def _finite_or_nan(v) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return math.nan
    return f if math.isfinite(f) else math.nan


def _label(text) -> str:
    """An axis label as text (_Canvas.labels wraps it to the figure)."""
    return str(text)


def _is_numeric(xs) -> bool:
    return all(isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) for x in xs)


def pt_px(points: float) -> float:
    """A length in points (1/72 in) in output pixels at DPI."""
    return points * DPI / 72.0


@lru_cache(maxsize=1)
def _mpl_data_path() -> str:
    """matplotlib.get_data_path() (the mpl-data folder beside the package) without importing matplotlib
    (~0.2 s): the plots only need its font; its colour maps are imported when a map is drawn."""
    spec = importlib.util.find_spec("matplotlib")
    if spec is not None and spec.origin:
        path = os.path.join(os.path.dirname(spec.origin), "mpl-data")
        if os.path.isfile(os.path.join(path, "fonts", "ttf", "DejaVuSans.ttf")):
            return path
    import matplotlib

    return matplotlib.get_data_path()


@lru_cache(maxsize=16)
def _font(size_px: int) -> ImageFont.FreeTypeFont:
    path = f"{_mpl_data_path()}/fonts/ttf/DejaVuSans.ttf"
    return ImageFont.truetype(path, size_px)


@lru_cache(maxsize=256)
def _rotated_text(text: str, font_px: int, angle: float) -> Image.Image:
    """The coverage mask ("L") of `text` drawn on its own tile and rotated by `angle` degrees
    (bicubic, expanded): the same for every plot it appears on (axis labels repeat across the report's
    plots), so it is drawn once. Read-only: callers paste through it."""
    font = _font(font_px)
    probe = ImageDraw.Draw(Image.new("L", (1, 1)))
    l, t, r, b = probe.multiline_textbbox((0, 0), text, font=font, align="center")
    tile = Image.new("L", (math.ceil(r - l) + 2, math.ceil(b - t) + 2), 0)
    ImageDraw.Draw(tile).multiline_text((1 - l, 1 - t), text, fill=255, font=font, align="center")
    return tile.rotate(angle, expand=True, resample=Image.BICUBIC)


def nice_ticks(lo: float, hi: float, max_ticks: int = 6) -> list[float]:
    """Tick values covering [lo, hi] at a step of 1, 2, 2.5 or 5 × 10^k: the smallest such step giving
    at most max_ticks ticks inside the range (matplotlib's MaxNLocator in spirit)."""
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
        return [lo] if math.isfinite(lo) else []
    raw = (hi - lo) / max(max_ticks - 1, 1)
    k = math.floor(math.log10(raw))
    for m in (1.0, 2.0, 2.5, 5.0, 10.0):
        step = m * 10.0 ** k
        first = math.ceil(lo / step - 1e-9)
        last = math.floor(hi / step + 1e-9)
        if last - first + 1 <= max_ticks:
            break
    return [round(i * step, 12) + 0.0 for i in range(first, last + 1)]


def tick_label(v: float, ticks: list[float]) -> str:
    """A tick value with as many decimals as the step needs, and a real minus sign."""
    step = abs(ticks[1] - ticks[0]) if len(ticks) > 1 else (abs(v) or 1.0)
    big = max(abs(t) for t in ticks) if ticks else abs(v)
    if big >= 1e5 or (step < 1e-4 and big > 0):
        text = f"{v:.3g}"
    else:
        d = 0                                        # fewest decimals that show the step exactly
        while d < 6 and abs(round(step * 10 ** d) - step * 10 ** d) > 1e-6 * 10 ** d:
            d += 1
        text = f"{v:.{d}f}"
    if float(text) == 0.0:
        text = text.lstrip("-")                      # no "−0.0"
    return text.replace("-", MINUS)


def _data_range(values: list[float], include_zero: bool = False, margin: float = 0.05) -> tuple[float, float]:
    v = [x for x in values if math.isfinite(x)]
    if include_zero:
        v.append(0.0)
    if not v:
        return 0.0, 1.0
    lo, hi = min(v), max(v)
    if hi - lo < 1e-12 * max(1.0, abs(hi)):
        pad = abs(hi) * 0.05 or 0.5
        return lo - pad, hi + pad
    pad = margin * (hi - lo)
    lo, hi = lo - pad, hi + pad
    if include_zero:                                 # bars stand on 0: no margin below (or above) it
        lo = 0.0 if min(v) >= 0.0 else lo
        hi = 0.0 if max(v) <= 0.0 else hi
    return lo, hi


class _Canvas:
    """One plot: an axes box inside a fixed-size figure, drawn at SUPERSAMPLE scale."""

    def __init__(self, size_in, left=0.17, right=0.97, bottom=0.2, top=0.88):
        self.w, self.h = round(size_in[0] * DPI), round(size_in[1] * DPI)
        self.s = SUPERSAMPLE * DENSITY
        self.img = Image.new("RGB", (self.w * self.s, self.h * self.s), "white")
        self.draw = ImageDraw.Draw(self.img)
        self.box = (left * self.w, (1.0 - top) * self.h, right * self.w, (1.0 - bottom) * self.h)
        self.xlim = self.ylim = (0.0, 1.0)
        self.tick_w = {"left": 0.0, "right": 0.0}    # widest y tick label per side (output px)
        self.tick_h = pt_px(TEXT_PT)                 # tallest x tick label (output px)

    # coordinates: output pixels (float) -> supersampled pixels
    def _p(self, x, y):
        return (x * self.s, y * self.s)

    def px(self, x, y, ylim=None):
        """Data (x, y) -> output pixel coordinates (y down)."""
        x0, y0, x1, y1 = self.box
        (a, b), (c, d) = self.xlim, (ylim or self.ylim)
        return (x0 + (x - a) / (b - a) * (x1 - x0), y1 - (y - c) / (d - c) * (y1 - y0))

    def text(self, x, y, text, size_pt=TEXT_PT, anchor="mm", fill="black", angle=0.0):
        """Text at output pixel (x, y); anchor as Pillow's ("mm" centre, "rt" right-top ...)."""
        font = _font(max(1, round(pt_px(size_pt) * self.s)))
        if not angle:
            self.draw.multiline_text(self._p(x, y), str(text), fill=fill, font=font, anchor=anchor,
                                     align="center", spacing=round(0.2 * pt_px(size_pt) * self.s))
            return
        rot = _rotated_text(str(text), max(1, round(pt_px(size_pt) * self.s)), float(angle))
        ox, oy = self._p(x, y)
        ax, ay = anchor[0], anchor[1]
        dx = {"l": 0, "m": rot.width / 2, "r": rot.width}[ax]
        dy = {"t": 0, "m": rot.height / 2, "b": rot.height}[ay if ay in "tmb" else "m"]
        self.img.paste(Image.new("RGB", rot.size, fill), (round(ox - dx), round(oy - dy)), rot)

    def line(self, pts, colour, width_pt, style="-"):
        """A polyline through output-pixel points, solid or with a matplotlib dash pattern."""
        w = max(1, round(pt_px(width_pt) * self.s))
        pts = [self._p(x, y) for x, y in pts]
        if len(pts) < 2:
            return
        dash = DASHES.get(style, None)
        if dash is None:
            self.draw.line(pts, fill=colour, width=w, joint="curve")
            return
        pattern = [d * pt_px(width_pt) * self.s for d in dash]
        piece = self._segment_drawer(colour, w)
        i, left, on = 0, pattern[0], True
        for (xa, ya), (xb, yb) in zip(pts[:-1], pts[1:]):
            seg = math.hypot(xb - xa, yb - ya)
            pos = 0.0
            while pos < seg:
                step = min(left, seg - pos)
                if on:
                    t0, t1 = pos / seg, (pos + step) / seg
                    piece([(xa + (xb - xa) * t0, ya + (yb - ya) * t0),
                           (xa + (xb - xa) * t1, ya + (yb - ya) * t1)])
                pos += step
                left -= step
                if left <= 1e-9:
                    i = (i + 1) % len(pattern)
                    left, on = pattern[i], not on

    def _segment_drawer(self, colour, width: int):
        """draw(points): ImageDraw.line(points, fill=colour, width=width) for the many short pieces of a
        dashed line, the colour resolved once: the same call Pillow's line() makes (draw_lines with the
        ink) without resolving the colour per piece. Falls back to ImageDraw.line when this Pillow has
        no such internals."""
        core, getink = getattr(self.draw, "draw", None), getattr(self.draw, "_getink", None)
        if core is None or getink is None or not hasattr(core, "draw_lines") or width == 0:
            return lambda points: self.draw.line(points, fill=colour, width=width)
        ink = getink(colour)[0]
        if ink is None:
            return lambda points: None
        return lambda points: core.draw_lines(points, ink, width)

    def marker(self, x, y, kind, colour, size_pt):
        """A filled marker ("o", "s", "^", "v", "D") of diameter size_pt at output pixel (x, y)."""
        r = pt_px(size_pt) * self.s / 2.0
        cx, cy = self._p(x, y)
        if kind == "s":
            self.draw.rectangle([cx - r, cy - r, cx + r, cy + r], fill=colour)
        elif kind == "^":
            self.draw.polygon([(cx, cy - r), (cx + r, cy + r), (cx - r, cy + r)], fill=colour)
        elif kind == "v":
            self.draw.polygon([(cx, cy + r), (cx + r, cy - r), (cx - r, cy - r)], fill=colour)
        elif kind == "D":
            self.draw.polygon([(cx, cy - r), (cx + r, cy), (cx, cy + r), (cx - r, cy)], fill=colour)
        elif kind:
            self.draw.ellipse([cx - r, cy - r, cx + r, cy + r], fill=colour)

    def rect(self, x0, y0, x1, y1, colour):
        (a, b), (c, d) = self._p(min(x0, x1), min(y0, y1)), self._p(max(x0, x1), max(y0, y1))
        self.draw.rectangle([a, b, c, d], fill=colour)

    def y_axis(self, ticks, ylim, side="left", colour="black", grid=True):
        """Tick marks and labels of a y axis (and the horizontal grid lines for the left one)."""
        x0, y0, x1, y1 = self.box
        for t in ticks:
            _, y = self.px(self.xlim[0], t, ylim)
            if not y0 - 0.5 <= y <= y1 + 0.5:
                continue
            if grid:
                self.line([(x0, y), (x1, y)], GRID_COLOUR, 0.6)
            lab = tick_label(t, ticks)
            self.tick_w[side] = max(self.tick_w[side], _font(round(pt_px(TEXT_PT) * self.s)).getlength(lab) / self.s)
            if side == "left":
                self.line([(x0 - pt_px(3.5), y), (x0, y)], "black", 0.8)
                self.text(x0 - pt_px(5.0), y, tick_label(t, ticks), anchor="rm", fill="black")
            else:
                self.line([(x1, y), (x1 + pt_px(3.5), y)], "black", 0.8)
                self.text(x1 + pt_px(5.0), y, tick_label(t, ticks), anchor="lm", fill="black")

    def x_axis(self, ticks, labels, rotate: bool, grid=True):
        x0, y0, x1, y1 = self.box
        for t, lab in zip(ticks, labels):
            x, _ = self.px(t, self.ylim[0])
            if not x0 - 0.5 <= x <= x1 + 0.5:
                continue
            if grid:
                self.line([(x, y0), (x, y1)], GRID_COLOUR, 0.6)
            self.line([(x, y1), (x, y1 + pt_px(3.5))], "black", 0.8)
            if rotate:
                wl = _font(round(pt_px(TEXT_PT) * self.s)).getlength(str(lab)) / self.s
                self.tick_h = max(self.tick_h, wl * 0.5 + pt_px(TEXT_PT) * 0.87)
                self.text(x + pt_px(2.0), y1 + pt_px(5.0), lab, anchor="rt", angle=30.0)
            else:
                self.text(x, y1 + pt_px(5.0), lab, anchor="mt")

    def frame(self):
        x0, y0, x1, y1 = self.box
        self.line([(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)], "black", 0.8)

    def fit(self, text: str, length_px: float) -> str:
        """`text` wrapped to lines of at most `length_px` (at TEXT_PT), two lines at most, the second
        ending in "…" when the rest does not fit."""
        text = " ".join(str(text).split())
        font = _font(round(pt_px(TEXT_PT) * self.s))
        if font.getlength(text) / self.s <= length_px:
            return text
        chars = max(8, int(len(text) * length_px / (font.getlength(text) / self.s)))
        lines = textwrap.wrap(text, chars)
        if len(lines) > 2:
            lines = [lines[0], lines[1][:max(1, chars - 1)].rstrip() + "…"]
        return "\n".join(lines)

    def labels(self, xlabel, ylabel, title, ylabel_colour="black", rotate_x=False, y2label=None, y2_colour=None):
        x0, y0, x1, y1 = self.box
        xlabel, ylabel = self.fit(xlabel, self.w * 0.95), self.fit(ylabel, self.h * 0.95)
        y2label = self.fit(y2label, self.h * 0.95) if y2label else y2label
        line = pt_px(TEXT_PT) * 1.2
        nx, ny = 1 + xlabel.count("\n"), 1 + ylabel.count("\n")
        below = y1 + pt_px(5.0) + self.tick_h + pt_px(2.0) + line * nx / 2
        self.text((x0 + x1) / 2, min(below, self.h - line * nx / 2), xlabel, anchor="mm")
        left = x0 - pt_px(5.0) - self.tick_w["left"] - pt_px(3.0) - line * ny / 2
        self.text(max(left, line * ny / 2), (y0 + y1) / 2, ylabel, anchor="mm", fill=ylabel_colour, angle=90.0)
        if y2label:
            n2 = 1 + y2label.count("\n")
            right = x1 + pt_px(5.0) + self.tick_w["right"] + pt_px(3.0) + line * n2 / 2
            self.text(min(right, self.w - line * n2 / 2), (y0 + y1) / 2, y2label, anchor="mm", fill=y2_colour,
                      angle=90.0)
        if title:
            self.text((x0 + x1) / 2, y0 - pt_px(4.0), title, size_pt=TITLE_PT, anchor="mb")

    def legend(self, entries, outside: bool, points):
        """entries: (label, style dict). Outside: to the right of the axes, top aligned; inside: the
        first of the corners (upper right, upper left, lower left, lower right) covering fewest points."""
        if not entries:
            return
        font = _font(max(1, round(pt_px(TEXT_PT) * self.s)))
        row = pt_px(TEXT_PT) * 1.3
        sample = pt_px(12.0)
        width = sample + pt_px(4.0) + max(font.getlength(lab) for lab, _ in entries) / self.s
        height = row * len(entries)
        x0, y0, x1, y1 = self.box
        pad = pt_px(4.0)
        if outside:
            lx, ly = x1 + 0.02 * (x1 - x0), y0
        else:
            corners = [(x1 - pad - width, y0 + pad), (x0 + pad, y0 + pad), (x0 + pad, y1 - pad - height),
                       (x1 - pad - width, y1 - pad - height)]

            def covered(c):
                return sum(1 for x, y in points if c[0] <= x <= c[0] + width and c[1] <= y <= c[1] + height)
            lx, ly = min(corners, key=covered)
        for i, (lab, st) in enumerate(entries):
            yc = ly + row * (i + 0.5)
            self.line([(lx, yc), (lx + sample, yc)], st["color"], 1.1, st.get("linestyle", "-"))
            if st.get("marker"):
                self.marker(lx + sample / 2, yc, st["marker"], st["color"], 2.5)
            self.text(lx + sample + pt_px(4.0), yc, lab, size_pt=TEXT_PT, anchor="lm")

    def uri(self) -> str:
        """The plot at DENSITY pixels per CSS pixel: quantized to PLOT_COLOURS colours (antialiased lines
        on white need few) and stored as lossless WebP (a third smaller than the same pixels as PNG)."""
        img = self.img.reduce(SUPERSAMPLE) if SUPERSAMPLE > 1 else self.img
        return _lossless_webp_uri(_quantized(img))

    def model(self) -> dict:
        """{uri, w, h}: the PNG and its size in CSS pixels (w × h; the PNG is DENSITY times that)."""
        return {"uri": self.uri(), "w": self.w, "h": self.h}


def _segments(pts):
    """Runs of consecutive finite points (NaN y is a gap)."""
    run = []
    for x, y in pts:
        if math.isfinite(x) and math.isfinite(y):
            run.append((x, y))
        elif run:
            yield run
            run = []
    if run:
        yield run


def _draw_line(cv, xs, ys, style, ylim=None, width_pt=1.4, marker_pt=3.0):
    pts = [cv.px(x, y, ylim) if math.isfinite(y) else (math.nan, math.nan) for x, y in zip(xs, ys)]
    for run in _segments(pts):
        cv.line(run, style["color"], width_pt, style.get("linestyle", "-"))
    if style.get("marker"):
        for x, y in pts:
            if math.isfinite(y):
                cv.marker(x, y, style["marker"], style["color"], marker_pt)
    return [p for p in pts if math.isfinite(p[1])]


def _hline(cv: _Canvas, y: float, colour: str) -> None:
    """A dashed horizontal line across the axes at data y."""
    _, yh = cv.px(cv.xlim[0], float(y))
    cv.line([(cv.box[0], yh), (cv.box[2], yh)], colour, 0.8, "--")


def _threshold_bands(cv: _Canvas, good: float, poor: float) -> None:
    """Tint the axes beyond poor (fail) and between poor and good (warn), clipped to the y range."""
    lo, hi = cv.ylim
    x0, _, x1, _ = cv.box
    fail = (lo, poor) if good > poor else (poor, hi)
    for a, b, tint in (fail + (FAIL_TINT,), (min(good, poor), max(good, poor), WARN_TINT)):
        a, b = max(a, lo), min(b, hi)
        if b > a:
            _, ya = cv.px(cv.xlim[0], a)
            _, yb = cv.px(cv.xlim[0], b)
            cv.rect(x0, ya, x1, yb, tint)


def _spans(cv: _Canvas, spans) -> None:
    """Grey dividers between x ranges, each range labelled just inside the top of the axes."""
    _, y0, _, y1 = cv.box
    for a, b, label in sorted(spans):
        a, b = max(a, cv.xlim[0]), min(b, cv.xlim[1])
        if b <= a:
            continue
        xa, _ = cv.px(a, cv.ylim[0])
        xb, _ = cv.px(b, cv.ylim[0])
        cv.line([(xa, y0), (xa, y1)], SPAN_COLOUR, 0.9, ":")
        cv.text((xa + xb) / 2, y0 + pt_px(2.0), label, anchor="mt", fill="#3c4043")


def plot_uri(plot: dict, title: str = "") -> str | None:
    """The PNG data URI of `plot_model` (None when it has no finite point)."""
    model = plot_model(plot, title)
    return model["uri"] if model else None


def plot_model(plot: dict, title: str = "") -> dict | None:
    """{uri, w, h} (CSS px) of one plot dict, or None when it has no finite point.

    plot: {"x": [...], "y": [...], "xlabel": str, "ylabel": str, "kind": "line"|"bar" (optional),
    "y2": [...], "y2label": str (optional second series, right-hand axis), "threshold": y of a
    dashed THRESHOLD_COLOUR line (optional)}. Missing y values (None, NaN) are gaps. Categorical x
    (strings) or kind="bar" draws bars; numeric x draws a line with markers.
    """
    xs = list(plot.get("x") or [])
    ys = [_finite_or_nan(v) for v in (plot.get("y") or [])]
    n = min(len(xs), len(ys))
    xs, ys = xs[:n], ys[:n]
    if n == 0 or not any(math.isfinite(v) for v in ys):
        return None
    y2 = [_finite_or_nan(v) for v in (plot.get("y2") or [])][:n]
    has_y2 = bool(y2) and any(math.isfinite(v) for v in y2)
    bar = plot.get("kind") == "bar" or not _is_numeric(xs)
    rotate = bar and n > 4
    threshold = plot.get("threshold")
    ref = [] if threshold is None else [float(threshold)]
    cv = _Canvas(FIGSIZE_IN, right=0.83 if y2 else 0.97, bottom=0.32 if rotate else 0.2)
    c0, c1 = LINE_COLOURS[0], LINE_COLOURS[1]
    if bar:
        width = 0.4 if y2 else 0.7
        pos = [float(i) for i in range(n)]
        cv.xlim = (-0.5 - 0.05 * n, n - 0.5 + 0.05 * n)
        cv.ylim = _data_range([0.0 if not math.isfinite(v) else v for v in ys] + ref, include_zero=True)
    else:
        pos = [float(x) for x in xs]
        cv.xlim = _data_range(pos)
        cv.ylim = _data_range(ys + ref)
    yt = nice_ticks(*cv.ylim)
    cv.y_axis(yt, cv.ylim)
    if bar:
        cv.x_axis(pos, [str(x) for x in xs], rotate, grid=True)
    else:
        xt = nice_ticks(*cv.xlim)
        cv.x_axis(xt, [tick_label(t, xt) for t in xt], False)
    if bar:
        off = width / 2 if y2 else 0.0
        for p, v in zip(pos, ys):
            if math.isfinite(v) and v != 0.0:
                (xa, ya), (xb, yb) = cv.px(p - off - width / 2, 0.0), cv.px(p - off + width / 2, v)
                cv.rect(xa, ya, xb, yb, c0)
    for y in ref:                                    # over the bars, under the line
        _hline(cv, y, THRESHOLD_COLOUR)
    if not bar:
        _draw_line(cv, pos, ys, {"color": c0, "marker": "o"})
    y2lim = None
    if has_y2:
        y2lim = _data_range([0.0 if not math.isfinite(v) else v for v in y2], include_zero=True) if bar \
            else _data_range(y2)
        cv.y_axis(nice_ticks(*y2lim), y2lim, side="right", grid=False)
        if bar:
            for p, v in zip(pos, y2):
                if math.isfinite(v) and v != 0.0:
                    (xa, ya), (xb, yb) = cv.px(p, 0.0, y2lim), cv.px(p + width, v, y2lim)
                    cv.rect(xa, ya, xb, yb, c1)
        else:
            _draw_line(cv, pos, y2, {"color": c1, "marker": "s"}, ylim=y2lim, width_pt=1.2)
    cv.frame()
    cv.labels(_label(plot.get("xlabel", "")), _label(plot.get("ylabel", "")), title,
              ylabel_colour=c0 if y2 else "black", rotate_x=rotate,
              y2label=_label(plot.get("y2label", "")) if has_y2 else None, y2_colour=c1)
    return cv.model()


def series_plot_uri(series: list[tuple], xlabel: str, ylabel: str, title: str = "",
                    hline: float | None = None, threshold: float | None = None, **bands) -> str | None:
    """The PNG data URI of `series_plot` (None when it has nothing to draw)."""
    model = series_plot(series, xlabel, ylabel, title, hline, threshold, **bands)
    return model["uri"] if model else None


def series_plot(series: list[tuple], xlabel: str, ylabel: str, title: str = "",
                hline: float | None = None, threshold: float | None = None, good: float | None = None,
                poor: float | None = None, spans=(), size_in=None) -> dict | None:
    """Several labelled (label, x, y[, style]) lines on one axis; None when no series has a finite point.

    style (optional dict): "color", "linestyle", "marker" for that line; without it lines take
    LINE_COLOURS in turn.

    Numeric x is plotted as numbers; when any series has categorical x (strings), every category is
    placed in first-seen order at 0, 1, 2 ... and labelled. hline: an optional dashed grey horizontal
    reference (e.g. 0); threshold: an optional dashed THRESHOLD_COLOUR one. Missing y values (None,
    NaN) are gaps. More than two lines: a wider figure
    (SERIES_FIGSIZE_IN) with the legend to the right of the axes.

    good, poor: a threshold's two points on the y axis: the side beyond poor is tinted FAIL_TINT,
    between them WARN_TINT, with a dashed green line at good and a dashed red one at poor.
    spans: (x0, x1, label) ranges of x divided by dotted lines and labelled at the top
    (e.g. the body bands of a lightness-by-height profile). Returns {uri, w, h} (CSS px) or None.
    """
    usable = []
    for i, item in enumerate(series):
        label, xs, ys = item[:3]
        style = {"color": LINE_COLOURS[i % len(LINE_COLOURS)], "linestyle": "-", "marker": "o",
                 **(item[3] if len(item) > 3 and item[3] else {})}
        xs = list(xs or [])
        y = [_finite_or_nan(v) for v in (ys or [])]
        m = min(len(xs), len(y))
        if m and any(math.isfinite(v) for v in y[:m]):
            usable.append((str(label), xs[:m], y[:m], style))
    if not usable:
        return None
    numeric = all(_is_numeric(xs) for _, xs, _, _ in usable)
    cats: list[str] = []
    if not numeric:
        for _, xs, _, _ in usable:
            for x in xs:
                if str(x) not in cats:
                    cats.append(str(x))
    outside = len(usable) > 2                        # many lines: the legend goes to the right
    rotate = len(cats) > 4
    size = size_in or (SERIES_FIGSIZE_IN if outside else FIGSIZE_IN)
    left = 0.17 if size_in is None else max(0.17, SMALL_LEFT_PX / (size[0] * DPI))   # a small plot: room for 2 lines
    cv = _Canvas(size, left=left, right=0.68 if outside else 0.97, bottom=0.32 if rotate else 0.2)
    lines = []
    for label, xs, y, style in usable:
        pos = [float(x) for x in xs] if numeric else [float(cats.index(str(x))) for x in xs]
        if len(pos) > MAX_MARKED_POINTS:             # dense profiles read better as plain lines
            style = {**style, "marker": None}
        lines.append((label, pos, y, style))
    allx = [x for _, pos, _, _ in lines for x in pos]
    refs = [(float(y), c) for y, c in ((hline, ZERO_COLOUR), (threshold, THRESHOLD_COLOUR)) if y is not None]
    graded = good is not None and poor is not None and good != poor
    if graded:
        refs += [(float(good), PASS_COLOUR), (float(poor), THRESHOLD_COLOUR)]
    ally = [v for _, _, y, _ in lines for v in y] + [y for y, _ in refs]
    spans = [(float(a), float(b), str(lab)) for a, b, lab in spans] if numeric else []
    cv.xlim, cv.ylim = _data_range(allx), _data_range(ally)
    if graded:                                       # under the grid and the lines
        _threshold_bands(cv, float(good), float(poor))
    if spans:
        _spans(cv, spans)
    yt = nice_ticks(*cv.ylim)
    cv.y_axis(yt, cv.ylim)
    if numeric:
        xt = nice_ticks(*cv.xlim)
        cv.x_axis(xt, [tick_label(t, xt) for t in xt], False)
    else:
        cv.x_axis([float(i) for i in range(len(cats))], cats, rotate)
    for y, colour in refs:
        _hline(cv, y, colour)
    points = []
    for label, pos, y, style in lines:
        points += _draw_line(cv, pos, y, style, width_pt=style.get("width", 1.1), marker_pt=2.5)
    cv.frame()
    cv.labels(_label(xlabel), _label(ylabel), title, rotate_x=rotate)
    if outside or usable[0][0]:
        cv.legend([(lab, st) for lab, _, _, st in lines], outside, points)
    return cv.model()


def scalar_map_rgb(values: np.ndarray) -> np.ndarray:
    """(H,W) float → (H,W,3) uint8 through a colour map: signed data on a diverging map symmetric about
    0 with a dark middle (blue negative, black 0, red positive: "berlin", so that a map that is mostly
    0 — an edge band on an empty field — stays visible, which white-middled "RdBu_r" is not), non-negative
    data on "magma" from 0 to its max.
    Non-finite pixels are mid grey."""
    v = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(v)
    out = np.full(v.shape + (3,), 128, np.uint8)
    if not finite.any():
        return out
    import matplotlib

    lo, hi = float(v[finite].min()), float(v[finite].max())
    if lo < 0.0:
        m = max(abs(lo), abs(hi)) or 1.0
        t = 0.5 + 0.5 * v / m
        cmap = matplotlib.colormaps[SIGNED_CMAP]
    else:
        t = v / (hi or 1.0)
        cmap = matplotlib.colormaps["magma"]
    rgb = cmap(np.clip(np.where(finite, t, 0.0), 0.0, 1.0))[..., :3]
    out[finite] = np.round(rgb[finite] * 255.0).astype(np.uint8)
    return out


def scalar_map_legend(values: np.ndarray) -> str:
    """How `scalar_map_rgb` coloured this map, for the caption: its colour scale and value range."""
    v = np.asarray(values, dtype=np.float64)
    fin = v[np.isfinite(v)]
    if fin.size == 0:
        return "no finite value"
    lo, hi = float(fin.min()), float(fin.max())
    if lo < 0.0:
        m = max(abs(lo), abs(hi))
        return f"light blue −{m:.3g} … black 0 … light red +{m:.3g}"
    return f"black 0 … light yellow {hi:.3g}"


def to_uint8_image(img: np.ndarray) -> np.ndarray:
    """An evidence array as uint8 (H,W), (H,W,3) or (H,W,4) for PNG; ValueError when it is not an image."""
    a = np.asarray(img)
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (3, 4)) or a.size == 0:
        raise ValueError(f"image of shape {a.shape}: expected (H,W), (H,W,3) or (H,W,4)")
    if a.dtype == np.bool_:
        return a.astype(np.uint8) * 255
    if a.dtype == np.uint8:
        return a
    if a.ndim == 2:
        return scalar_map_rgb(a)
    f = np.nan_to_num(a.astype(np.float64), nan=0.0, posinf=1.0, neginf=0.0)
    scale = 255.0 if f.max(initial=0.0) <= 1.0 else 1.0      # float colour in [0,1] or already 0..255
    return np.clip(np.round(f * scale), 0, 255).astype(np.uint8)


def _fitted(img: np.ndarray, max_px: int | None) -> Image.Image:
    pil = Image.fromarray(to_uint8_image(img))
    if max_px is not None and max(pil.size) > max_px:
        k = max_px / max(pil.size)
        pil = pil.resize((max(1, round(pil.size[0] * k)), max(1, round(pil.size[1] * k))), Image.LANCZOS)
    return pil


def lossless_webp_uri(img: np.ndarray) -> str:
    """Lossless WebP data URI of an evidence image (exact pixels, typically ~half the PNG's bytes)."""
    return _lossless_webp_uri(Image.fromarray(to_uint8_image(img)))


def image_uri(img: np.ndarray, max_px: int | None = None) -> str:
    """PNG data URI of an evidence image (see `to_uint8_image`); shrunk (Lanczos) to fit max_px × max_px."""
    return png_bytes_uri(png_bytes(_fitted(img, max_px)))
