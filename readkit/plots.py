"""Pictures for the HTML report as self-contained ``data:`` URIs: small matplotlib plots and arrays.

Everything here is deterministic for the same input (fixed figure size and dpi, the Agg backend,
no software/date metadata in the PNG), so the same AuditResult gives the same page byte for byte.

- `plot_uri(plot)` draws an analyzer's evidence ``"plot"`` dict (ANALYZERS.md: x, y, xlabel, ylabel,
  optional kind="bar", y2/y2label for a second series on its own axis) as a PNG data URI.
- `series_plot_uri(series, ...)` overlays several (x, y) lines (e.g. every team and view of one class).
- `image_uri(array)` encodes an evidence image: uint8 RGB/RGBA as is, bool masks as white on black,
  float maps through a colour map (signed maps diverging around 0, non-negative maps 0..max).
"""
from __future__ import annotations

import base64
import io
import math
import textwrap

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402  (no pyplot: no global figure state)
from PIL import Image  # noqa: E402

FIGSIZE_IN = (4.0, 2.6)         # inches; at DPI 80 → 320 × 208 px
SERIES_FIGSIZE_IN = (5.0, 2.6)  # overlays of more than two lines, legend on the right: 400 × 208 px
MAX_MARKED_POINTS = 20          # lines with more points are drawn without markers
DPI = 80
LINE_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf", "#7f7f7f")
PNG_METADATA = {"Software": None}


def png_bytes_uri(data: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _finite_or_nan(v) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return math.nan
    return f if math.isfinite(f) else math.nan


def _figure_uri(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, metadata=PNG_METADATA)
    return png_bytes_uri(buf.getvalue())


def _label(text) -> str:
    """Axis labels longer than 38 characters wrap onto two lines (so they fit the fixed figure)."""
    return "\n".join(textwrap.wrap(str(text), 38)[:2]) if len(str(text)) > 38 else str(text)


def _is_numeric(xs) -> bool:
    return all(isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) for x in xs)


def _new_axes(right: float = 0.97, bottom: float = 0.2, size=FIGSIZE_IN):
    fig = Figure(figsize=size, dpi=DPI)
    fig.subplots_adjust(left=0.17, right=right, bottom=bottom, top=0.88)   # fixed margins: fast, stable
    ax = fig.add_subplot()
    ax.tick_params(labelsize=7)
    ax.grid(True, color="#dddddd", linewidth=0.6)
    ax.set_axisbelow(True)
    return fig, ax


def plot_uri(plot: dict, title: str = "") -> str | None:
    """PNG data URI of one evidence plot dict, or None when it has no finite point.

    plot: {"x": [...], "y": [...], "xlabel": str, "ylabel": str, "kind": "line"|"bar" (optional),
    "y2": [...], "y2label": str (optional second series, right-hand axis)}. Missing y values (None,
    NaN) are gaps. Categorical x (strings) or kind="bar" draws bars; numeric x draws a line with markers.
    """
    xs = list(plot.get("x") or [])
    ys = [_finite_or_nan(v) for v in (plot.get("y") or [])]
    n = min(len(xs), len(ys))
    xs, ys = xs[:n], ys[:n]
    if n == 0 or not any(math.isfinite(v) for v in ys):
        return None
    y2 = [_finite_or_nan(v) for v in (plot.get("y2") or [])][:n]
    bar = plot.get("kind") == "bar" or not _is_numeric(xs)
    fig, ax = _new_axes(right=0.83 if y2 else 0.97, bottom=0.32 if bar and n > 4 else 0.2)
    if bar:
        pos = np.arange(n, dtype=float)
        width = 0.4 if y2 else 0.7
        ax.bar(pos - (width / 2 if y2 else 0.0), np.nan_to_num(ys, nan=0.0), width=width, color=LINE_COLOURS[0])
        ax.set_xticks(pos)
        ax.set_xticklabels([str(x) for x in xs], rotation=30 if n > 4 else 0, ha="right" if n > 4 else "center")
    else:
        pos = np.asarray([float(x) for x in xs])
        ax.plot(pos, ys, marker="o", markersize=3, color=LINE_COLOURS[0], linewidth=1.4)
    ax.set_xlabel(_label(plot.get("xlabel", "")), fontsize=7)
    ax.set_ylabel(_label(plot.get("ylabel", "")), fontsize=7, color=LINE_COLOURS[0] if y2 else "black")
    if y2 and any(math.isfinite(v) for v in y2):
        ax2 = ax.twinx()
        ax2.tick_params(labelsize=7)
        if bar:
            ax2.bar(pos + 0.2, np.nan_to_num(y2, nan=0.0), width=0.4, color=LINE_COLOURS[1])
        else:
            ax2.plot(pos, y2, marker="s", markersize=3, color=LINE_COLOURS[1], linewidth=1.2)
        ax2.set_ylabel(_label(plot.get("y2label", "")), fontsize=7, color=LINE_COLOURS[1])
    if title:
        ax.set_title(title, fontsize=8)
    return _figure_uri(fig)


def series_plot_uri(series: list[tuple], xlabel: str, ylabel: str, title: str = "",
                    hline: float | None = None) -> str | None:
    """Several labelled (label, x, y[, style]) lines on one axis; None when no series has a finite point.

    style (optional dict): "color", "linestyle", "marker" for that line; without it lines take
    LINE_COLOURS in turn.

    Numeric x is plotted as numbers; when any series has categorical x (strings), every category is
    placed in first-seen order at 0, 1, 2 ... and labelled. hline: an optional dashed horizontal
    reference (e.g. 0). Missing y values (None, NaN) are gaps. More than two lines: a wider figure
    (SERIES_FIGSIZE_IN) with the legend to the right of the axes.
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
    fig, ax = _new_axes(right=0.68 if outside else 0.97, bottom=0.32 if len(cats) > 4 else 0.2,
                        size=SERIES_FIGSIZE_IN if outside else FIGSIZE_IN)
    for label, xs, y, style in usable:
        pos = [float(x) for x in xs] if numeric else [float(cats.index(str(x))) for x in xs]
        if len(pos) > MAX_MARKED_POINTS:             # dense profiles read better as plain lines
            style = {**style, "marker": None}
        ax.plot(pos, y, markersize=2.5, linewidth=1.1, label=label, **style)
    if not numeric:
        ax.set_xticks(np.arange(len(cats), dtype=float))
        ax.set_xticklabels(cats, rotation=30 if len(cats) > 4 else 0, ha="right" if len(cats) > 4 else "center")
    if hline is not None:
        ax.axhline(hline, color="#555555", linewidth=0.8, linestyle="--")
    ax.set_xlabel(_label(xlabel), fontsize=7)
    ax.set_ylabel(_label(ylabel), fontsize=7)
    if title:
        ax.set_title(title, fontsize=8)
    if outside:
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.02, 1.0), frameon=False, borderaxespad=0.0)
    elif usable[0][0]:
        ax.legend(fontsize=6, loc="best", frameon=False)
    return _figure_uri(fig)


def scalar_map_rgb(values: np.ndarray) -> np.ndarray:
    """(H,W) float → (H,W,3) uint8 through a colour map: signed data on a diverging map symmetric about
    0 (blue negative, red positive, "RdBu_r"), non-negative data on "magma" from 0 to its max.
    Non-finite pixels are mid grey."""
    v = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(v)
    out = np.full(v.shape + (3,), 128, np.uint8)
    if not finite.any():
        return out
    lo, hi = float(v[finite].min()), float(v[finite].max())
    if lo < 0.0:
        m = max(abs(lo), abs(hi)) or 1.0
        t = 0.5 + 0.5 * v / m
        cmap = matplotlib.colormaps["RdBu_r"]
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
        return f"blue −{m:.3g} … white 0 … red +{m:.3g}"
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


def image_uri(img: np.ndarray, max_px: int | None = None) -> str:
    """PNG data URI of an evidence image (see `to_uint8_image`); shrunk (Lanczos) to fit max_px × max_px."""
    pil = Image.fromarray(to_uint8_image(img))
    if max_px is not None and max(pil.size) > max_px:
        s = max_px / max(pil.size)
        pil = pil.resize((max(1, round(pil.size[0] * s)), max(1, round(pil.size[1] * s))), Image.LANCZOS)
    buf = io.BytesIO()
    pil.save(buf, format="PNG", optimize=False)
    return png_bytes_uri(buf.getvalue())
