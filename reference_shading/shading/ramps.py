"""Ramp and texture lookups: 1D warp / cel ramps, 2D toon textures, and UV texture sampling.

The addressing conventions, stated here once:

- *Ramp tables* (`ramp_lookup` of an (M,C) array: a warp ramp read from an image, Lake's cel
  texture): a 1-D texture as a GPU samples one (tex1D, as the Source shaders read the light warp):
  texel i is centred at (i + 0.5) / M, the coordinate is clamped to the edge (below the first
  centre the first texel holds, above the last the last), "linear" interpolates between the two
  nearest centres, "nearest" takes the texel containing t (floor(t M)). A 1-texel ramp is a constant.
- *Colour stops* (`ramp_lookup` of a `ColourStops`, what `ramp_from_stops` makes of a material's
  [[position, colour], ...] list): evaluated exactly, piecewise linear in linear RGB between the
  stops at the input value itself (no table in between), held constant outside the first and last.
- *Toon textures* (`texture2d_lookup`, X-Toon): clamped, texel centres at the ends
  (index = t (size - 1)), so t = 0 and t = 1 read exactly the first and last texels.
- *Surface textures* (`sample_texture`, used by the renderer for albedo, masks, exponent maps): wrap
  (repeat) addressing, texel centres at (i + 0.5) / W, v = 0 at the bottom row (glTF/OBJ convention:
  row coordinate = (1 - v) * H).

Ramp, stop and toon coordinates are clamped to [0,1] with NaN -> 0 (SHADING.md section 5, "ramp
lookups at exactly 0 and 1"). All functions are elementwise numpy over flat sample arrays (no
per-pixel matmul).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .common import gather_rows

FILTERS = ("linear", "nearest")
MAX_STOPS = 256           # colour stops in one ramp (untrusted input; the lookup makes a pass per stop)


class ColourStops(NamedTuple):
    """A ramp given as colour stops, evaluated exactly by `ramp_lookup` (make one with `ramp_from_stops`).

    positions: (K,) non-decreasing in [0,1]; colours: (K,3) linear RGB, colours[k] at positions[k].
    """

    positions: np.ndarray
    colours: np.ndarray


def _out_dtype(*arrays) -> np.dtype:
    """float32 when every floating input is float32, else float64 (integers count as float64)."""
    kinds = [np.asarray(a).dtype for a in arrays]
    if kinds and all(k == np.float32 for k in kinds):
        return np.dtype(np.float32)
    return np.dtype(np.float64)


def _check_filter(filter: str) -> None:
    if filter not in FILTERS:
        raise ValueError(f"ramp filter {filter!r}: expected one of {FILTERS}")


def check_ramp(ramp, what: str) -> None:
    """ValueError naming `what` unless `ramp` is a ColourStops of 1 to MAX_STOPS stops (positions
    non-decreasing in [0,1], (K,3) colours) or an (M,3) table with M >= 1."""
    if isinstance(ramp, ColourStops):
        pos, cols = np.asarray(ramp.positions), np.asarray(ramp.colours)
        if (pos.ndim != 1 or not 1 <= len(pos) <= MAX_STOPS or cols.shape != (len(pos), 3) or np.any(np.diff(pos) < 0)
                or not np.all((pos >= 0) & (pos <= 1))):
            raise ValueError(f"{what}: expected 1 to {MAX_STOPS} stops, positions non-decreasing in [0,1] and (K,3) colours, "
                             f"got positions {pos.shape} and colours {cols.shape}")
        return
    w = np.asarray(ramp)
    if w.ndim != 2 or w.shape[1] != 3 or w.shape[0] < 1:
        raise ValueError(f"{what}: expected an (M,3) ramp, got shape {w.shape}")


def scaled(ramp, k: float):
    """The ramp k ramp(t) (a table or ColourStops): k ramp(t) = ramp_lookup(scaled(ramp, k), t),
    bit for bit when k is a power of two (the engine's warp doubling)."""
    if isinstance(ramp, ColourStops):
        return ColourStops(ramp.positions, k * np.asarray(ramp.colours))
    return k * np.asarray(ramp)


def ramp_lookup(ramp, t, filter: str = "linear") -> np.ndarray:
    """Look a 1D ramp up at t.

    ramp: a ColourStops (evaluated exactly, `filter` does not apply), or (M,C) or (M,) texels
    (M >= 1, linear values) sampled as a GPU samples a 1-D texture (module docstring): texel i
    centred at (i + 0.5)/M, clamp to edge; "linear" between the two nearest centres, "nearest" the
    texel floor(t M) (with M = 2 the boundary is at exactly t = 0.5, ties go up).
    t: (N,) coordinates; clamped to [0,1], NaN -> 0.
    Returns (N,C) (or (N,) for a 1D table) in the dtype of t (float64 for non-float t).
    """
    _check_filter(filter)
    t = np.asarray(t)
    dtype = t.dtype if t.dtype in (np.float32, np.float64) else np.dtype(np.float64)
    if isinstance(ramp, ColourStops):
        return _stops_lookup(ramp, t, dtype)
    ramp = np.asarray(ramp)
    if ramp.ndim not in (1, 2) or ramp.shape[0] < 1:
        raise ValueError(f"ramp: expected an (M,C) or (M,) array with M >= 1, got shape {ramp.shape}")
    ramp = ramp.astype(dtype, copy=False)
    m = ramp.shape[0]
    if m == 1:
        return np.broadcast_to(ramp[0], t.shape + ramp.shape[1:]).copy()
    # x = t M - 1/2: the coordinate in texels, texel i's centre at x = i; clamp to edge: x in [0, M-1]
    x = np.multiply(t, m, dtype=dtype)
    x -= dtype.type(0.5)
    np.minimum(x, dtype.type(m - 1), out=x)
    np.fmax(x, dtype.type(0), out=x)                      # NaN -> 0
    if filter == "nearest":
        return gather_rows(ramp, np.floor(x + dtype.type(0.5)).astype(np.intp))     # floor(t M), clamped
    i0 = x.astype(np.intp)                                # x >= 0: truncation is floor
    np.minimum(i0, m - 2, out=i0)
    frac = np.subtract(x, i0, dtype=dtype, casting="unsafe")     # x - float(i0) in one pass
    cols = ramp.reshape(m, -1)
    out = _piecewise_linear(cols[:-1], cols[1:] - cols[:-1], i0, frac)     # per texel pair i0, i0 + 1
    return out if ramp.ndim == 2 else out[..., 0]


def _stops_lookup(stops: ColourStops, t, dtype) -> np.ndarray:
    """(N,3) piecewise-linear colours at t, in `dtype`: colour_i + slope_i (t - pos_i) for the last
    stop i at or below t (at two stops of one position, a hard edge, the later one), the end
    colours held outside the stops, NaN -> t = 0: what np.interp gives, but the stop is found by
    K - 1 comparisons (K <= MAX_STOPS) and each channel read like a table (np.interp, channel by
    channel, measured 4-9x slower on 40k float32 samples on the 2-core VM)."""
    pos = np.asarray(stops.positions, dtype)
    cols = np.asarray(stops.colours, dtype)
    x = np.fmax(np.minimum(t, dtype.type(1)), dtype.type(0))   # [0,1], NaN -> 0
    i = np.zeros(x.shape, np.uint8)
    for p in pos[1:]:
        i += x >= p
    i = i.astype(np.intp)
    slope = np.zeros((len(pos), 3), dtype)                # past the last stop: 0, its colour holds
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        slope[:-1] = np.diff(cols, axis=0) / np.diff(pos)[:, None]
    slope[~np.isfinite(slope)] = 0                        # a hard edge (width 0, or too narrow for its slope)
    d = x - pos.take(i, mode="wrap")
    np.fmax(d, dtype.type(0), out=d)                      # below the first stop (i = 0, d < 0) its colour holds
    return _piecewise_linear(cols, slope, i, d)


def _piecewise_linear(start, slope, i, d) -> np.ndarray:
    """(N,C) start[i] + slope[i] d in d's dtype, channel by channel into contiguous columns, each a
    take from a contiguous (K,) table ("wrap" only skips the bounds check: 0 <= i < K here)."""
    out = np.empty(d.shape + (start.shape[1],), d.dtype, order="F")
    base = np.empty_like(d)
    for ch in range(start.shape[1]):
        o = out[..., ch]
        np.ascontiguousarray(slope[:, ch]).take(i, out=o, mode="wrap")
        o *= d
        np.ascontiguousarray(start[:, ch]).take(i, out=base, mode="wrap")
        o += base
    return out


def ramp_from_stops(stops) -> ColourStops:
    """ColourStops from [(pos, (r,g,b)), ...], pos in [0,1], colours linear RGB.

    Stops are sorted by position (stable, so two stops at one position make a hard edge, the later
    one holding from that position on). `ramp_lookup` evaluates the result exactly.
    """
    if not stops or len(stops) > MAX_STOPS:
        raise ValueError(f"ramp stops: expected 1 to {MAX_STOPS} (pos, (r,g,b)) stops, got {len(stops)}")
    pos, cols = [], []
    for k, stop in enumerate(stops):
        try:
            p, c = stop
            c = [float(x) for x in c]
            p = float(p)
        except (TypeError, ValueError):
            raise ValueError(f"ramp stop {k}: expected (pos, (r,g,b)), got {stop!r}") from None
        if len(c) != 3 or not 0.0 <= p <= 1.0:
            raise ValueError(f"ramp stop {k}: expected pos in [0,1] and 3 colour values, got {stop!r}")
        pos.append(p)
        cols.append(c)
    order = np.argsort(np.asarray(pos), kind="stable")
    return ColourStops(np.asarray(pos)[order], np.asarray(cols)[order])


def texture2d_lookup(tex, x, y) -> np.ndarray:
    """Bilinear, clamped lookup of a 2D toon texture (X-Toon, Barla et al. 2006).

    tex: (H,W,C) or (H,W). x: (N,) along the width (column index x*(W-1)); y: (N,) along the height
    (row index y*(H-1), so row 0 is y = 0: flip an image stored top-down with tex[::-1] if its
    y = 1 is the top row). Both clamped to [0,1] (NaN -> 0); texel centres at the ends, 1-texel axes
    are constant. Returns (N,C) (or (N,)) in the dtype of x and y.
    """
    tex = np.asarray(tex)
    if tex.ndim not in (2, 3) or tex.shape[0] < 1 or tex.shape[1] < 1:
        raise ValueError(f"toon texture: expected an (H,W,C) or (H,W) array, got shape {tex.shape}")
    dtype = _out_dtype(x, y)
    tex = tex.astype(dtype, copy=False)
    h, w = tex.shape[:2]

    def axis(coord, size):
        c = np.clip(np.nan_to_num(np.asarray(coord, dtype=dtype), nan=0.0), 0.0, 1.0) * max(size - 1, 0)
        i0 = np.minimum(np.floor(c).astype(np.intp), max(size - 2, 0))
        i1 = np.minimum(i0 + 1, size - 1)
        return i0, i1, c - i0.astype(dtype)

    c0, c1, fx = axis(x, w)
    r0, r1, fy = axis(y, h)
    if tex.ndim == 3:
        fx, fy = fx[..., None], fy[..., None]
    top = tex[r0, c0] * (1.0 - fx) + tex[r0, c1] * fx
    bottom = tex[r1, c0] * (1.0 - fx) + tex[r1, c1] * fx
    return top * (1.0 - fy) + bottom * fy


def sample_texture(tex, uv, filter: str = "linear") -> np.ndarray:
    """Sample a surface texture at uv with wrap (repeat) addressing.

    tex: (H,W,C) or (H,W) (decoded already: colour textures in linear RGB). uv: (N,2).
    Column coordinate u*W, row coordinate (1 - v)*H (v = 0 is the bottom row), texel centres at
    integer + 0.5. "linear" is bilinear between the four nearest texel centres, wrapping at the edges;
    "nearest" takes the texel containing the point. 1x1 textures are constant. Non-finite uv -> 0.
    Returns (N,C) (or (N,)) float32 when tex and uv are float32, else float64.
    """
    _check_filter(filter)
    tex = np.asarray(tex)
    if tex.ndim not in (2, 3) or tex.shape[0] < 1 or tex.shape[1] < 1:
        raise ValueError(f"texture: expected an (H,W,C) or (H,W) array, got shape {tex.shape}")
    uv = np.asarray(uv)
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise ValueError(f"texture uv: expected an (N,2) array, got shape {uv.shape}")
    dtype = _out_dtype(tex, uv)
    tex = tex.astype(dtype, copy=False)
    h, w = tex.shape[:2]
    uvf = np.nan_to_num(uv.astype(np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    s = uvf[:, 0] * w
    t = (1.0 - uvf[:, 1]) * h
    if filter == "nearest":
        col = np.mod(np.floor(s).astype(np.int64), w)
        row = np.mod(np.floor(t).astype(np.int64), h)
        return tex[row, col]
    s = s - 0.5
    t = t - 0.5
    c0f = np.floor(s)
    r0f = np.floor(t)
    fx = (s - c0f).astype(dtype)
    fy = (t - r0f).astype(dtype)
    c0 = np.mod(c0f.astype(np.int64), w)
    c1 = np.mod(c0 + 1, w)
    r0 = np.mod(r0f.astype(np.int64), h)
    r1 = np.mod(r0 + 1, h)
    if tex.ndim == 3:
        fx, fy = fx[:, None], fy[:, None]
    top = tex[r0, c0] * (1.0 - fx) + tex[r0, c1] * fx
    bottom = tex[r1, c0] * (1.0 - fx) + tex[r1, c1] * fx
    return top * (1.0 - fy) + bottom * fy
