"""Ramp and texture lookups: 1D warp / cel ramps, 2D toon textures, and UV texture sampling.

Two addressing conventions, both stated here once:

- *Ramps and toon textures* (`ramp_lookup`, `texture2d_lookup`): the coordinate t in [0,1] is clamped,
  and the texel centres sit at the ends: index = t * (M - 1), so t = 0 reads exactly the first texel
  and t = 1 exactly the last (SHADING.md section 5, "ramp lookups at exactly 0 and 1"). A 1-texel ramp
  is a constant.
- *Surface textures* (`sample_texture`, used by the renderer for albedo, masks, exponent maps): wrap
  (repeat) addressing, texel centres at (i + 0.5) / W, v = 0 at the bottom row (glTF/OBJ convention:
  row coordinate = (1 - v) * H).

All functions are elementwise numpy over flat sample arrays (no per-pixel matmul).
"""
from __future__ import annotations

import numpy as np

from .common import gather_rows

FILTERS = ("linear", "nearest")


def _out_dtype(*arrays) -> np.dtype:
    """float32 when every floating input is float32, else float64 (integers count as float64)."""
    kinds = [np.asarray(a).dtype for a in arrays]
    if kinds and all(k == np.float32 for k in kinds):
        return np.dtype(np.float32)
    return np.dtype(np.float64)


def _check_filter(filter: str) -> None:
    if filter not in FILTERS:
        raise ValueError(f"ramp filter {filter!r}: expected one of {FILTERS}")


def ramp_lookup(ramp, t, filter: str = "linear") -> np.ndarray:
    """Look a 1D ramp up at t.

    ramp: (M,C) or (M,) texels (M >= 1), linear values. t: (N,) coordinates; clamped to [0,1], NaN -> 0.
    index = t * (M - 1); "linear" interpolates the two neighbouring texels, "nearest" takes
    floor(index + 0.5) (so with M = 2 the boundary is at exactly t = 0.5, ties go up).
    Returns (N,C) (or (N,) for a 1D ramp) in the dtype of t (float64 for non-float t).
    """
    _check_filter(filter)
    ramp = np.asarray(ramp)
    if ramp.ndim not in (1, 2) or ramp.shape[0] < 1:
        raise ValueError(f"ramp: expected an (M,C) or (M,) array with M >= 1, got shape {ramp.shape}")
    t = np.asarray(t)
    dtype = t.dtype if t.dtype in (np.float32, np.float64) else np.dtype(np.float64)
    ramp = ramp.astype(dtype, copy=False)
    m = ramp.shape[0]
    tc = np.fmax(np.minimum(t.astype(dtype, copy=False), dtype.type(1)), dtype.type(0))   # [0,1], NaN -> 0
    if m == 1:
        return np.broadcast_to(ramp[0], tc.shape + ramp.shape[1:]).copy()
    idx = tc * (m - 1)
    if filter == "nearest":
        i = np.minimum(np.floor(idx + 0.5).astype(np.intp), m - 1)
        return gather_rows(ramp, i)
    i0 = idx.astype(np.intp)                             # idx >= 0: truncation is floor
    np.minimum(i0, m - 2, out=i0)
    frac = np.subtract(idx, i0, dtype=dtype, casting="unsafe")     # idx - float(i0) in one pass
    # per texel pair: value = ramp[i0] + slope[i0] frac, channel by channel into contiguous columns,
    # each a take from a contiguous table ("wrap" only skips the bounds check: 0 <= i0 <= m - 2)
    cols = ramp.reshape(m, -1)
    out = np.empty(tc.shape + (cols.shape[1],), dtype, order="F")
    base = np.empty_like(tc)
    for ch in range(cols.shape[1]):
        o = out[..., ch]
        np.ascontiguousarray(cols[1:, ch] - cols[:-1, ch]).take(i0, out=o, mode="wrap")
        o *= frac
        np.ascontiguousarray(cols[:-1, ch]).take(i0, out=base, mode="wrap")
        o += base
    return out if ramp.ndim == 2 else out[..., 0]


def ramp_from_stops(stops, size: int = 256) -> np.ndarray:
    """An (size,3) linear-RGB ramp from colour stops [(pos, (r,g,b)), ...], pos in [0,1].

    Texel i sits at position i / (size - 1) (the `ramp_lookup` convention); between stops the colour
    is interpolated linearly in linear RGB, outside the first/last stop it is held constant.
    Stops are sorted by position (stable, so two stops at one position make a hard edge).
    """
    if size < 1:
        raise ValueError(f"ramp size {size}: expected >= 1")
    if not stops:
        raise ValueError("ramp stops: expected at least one (pos, (r,g,b)) stop")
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
    pos = np.asarray(pos)[order]
    cols = np.asarray(cols)[order]
    x = np.linspace(0.0, 1.0, size) if size > 1 else np.zeros(1)
    return np.stack([np.interp(x, pos, cols[:, ch]) for ch in range(3)], axis=1)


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
