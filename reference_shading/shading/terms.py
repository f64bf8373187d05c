"""Shared per-sample building blocks of the shading models (SHADING.md sections 1, 2, 4, 5).

Each is a small pure function over flat (N,) or (N,3) arrays. The models compose them; the
model modules keep their own module-level term functions (so a test can monkeypatch one).
"""
from __future__ import annotations

import numpy as np

from .common import dot, normalize, sat

# Rec. 709 / sRGB-primaries luminance weights for linear RGB.
LUMA = (0.2126, 0.7152, 0.0722)


def float_dtype(*arrays) -> np.dtype:
    """float32 when every array is float32, else float64: models return the precision they were given."""
    if arrays and all(np.asarray(a).dtype == np.float32 for a in arrays):
        return np.dtype(np.float32)
    return np.dtype(np.float64)


def as_rgb(value, dtype, name: str) -> np.ndarray:
    """A (3,) colour (or (N,3) array) as `dtype`; ValueError naming `name` otherwise."""
    arr = np.asarray(value, dtype=dtype)
    if arr.shape[-1:] != (3,):
        raise ValueError(f"material {name}: expected an (r,g,b) colour, got {value!r}")
    return arr


def shading_normal(n, ng=None, v=None) -> np.ndarray:
    """Unit shading normal; zero-length rows fall back to the geometric normal, then to v, then 0.

    SHADING.md section 5 (zero-length normals from degenerate or collapsed geometry): never NaN.
    The fallbacks are computed only for the rows that need them.
    """
    len2 = dot(n, n)
    ok = len2 > 1e-40
    out = n / np.sqrt(np.where(ok, len2, 1.0))[:, None]
    if ok.all():
        return out
    bad = ~ok
    fallback = np.zeros((int(bad.sum()), 3), dtype=out.dtype)
    for alt in (v, ng):                      # later entries take precedence: ng, then v
        if alt is not None:
            fallback = normalize(np.asarray(alt, dtype=out.dtype)[bad], fallback=fallback)
    out[bad] = fallback
    return out


def surface_normal(surface, dtype) -> np.ndarray:
    """The surface's shading normal in `dtype`: as given when surface.unit_normals says it is unit
    already, else through shading_normal (with the geometric normal and v as fallbacks)."""
    n = np.asarray(surface.n, dtype)
    if surface.unit_normals:
        return n
    return shading_normal(n, np.asarray(surface.ng, dtype), np.asarray(surface.v, dtype))


def reflect(x, n) -> np.ndarray:
    """r = 2 (n.x) n - x, the reflection of x about n (rows of (N,3))."""
    return 2.0 * dot(n, x)[:, None] * n - x


def reflect_dot(ndotl, ndotv, vdotl, twice_ndotv=None) -> np.ndarray:
    """l.r_v = v.r_l = 2 (n.l)(n.v) - v.l, from three dot products (no reflected vector needed);
    twice_ndotv = 2 (n.v), if known, gives the same bits with one pass less (x2 is exact)."""
    out = ndotl * (2.0 * ndotv if twice_ndotv is None else twice_ndotv)
    out -= vdotl
    return out


def luminance(rgb) -> np.ndarray:
    """Y of linear RGB (Rec. 709 weights): 0.2126 R + 0.7152 G + 0.0722 B."""
    return LUMA[0] * rgb[..., 0] + LUMA[1] * rgb[..., 1] + LUMA[2] * rgb[..., 2]


def half_lambert(ndotl, alpha: float = 0.5, beta: float = 0.5) -> np.ndarray:
    """h = sat(alpha (n.l) + beta): n.l = -1, 0, 1 -> 0, 0.5, 1 with the default 0.5, 0.5."""
    return sat(alpha * ndotl + beta)


def view_fresnel(ndotv) -> np.ndarray:
    """f = sat(1 - n.v) in [0,1], also for back-facing shading normals (n.v < 0 gives 1)."""
    return sat(1.0 - ndotv)


def rim_fresnel(ndotv) -> np.ndarray:
    """f_r = sat(1 - n.v)^4 (SHADING.md sections 1 and 2)."""
    f = view_fresnel(ndotv)
    f2 = f * f
    return f2 * f2


def fresnel_ranges(ndotv, ranges=(0.0, 0.5, 1.0)) -> np.ndarray:
    """Source "fresnel ranges" f_s (SHADING.md section 2).

    g = f^2 with f = sat(1 - n.v); f_s = lerp(min, mid, 2g) for g < 0.5, lerp(mid, max, 2g - 1)
    otherwise. The default (0, 0.5, 1) gives f_s = (1 - n.v)^2. Values in [min(ranges), max(ranges)].
    Each of min, mid, max may be a number or an (N,) array (one value per sample).
    """
    lo, mid, hi = (x if isinstance(x, np.ndarray) else float(x) for x in ranges)   # floats or (N,) each
    f = view_fresnel(ndotv)
    g = f * f
    if not any(isinstance(x, np.ndarray) for x in (lo, mid, hi)) and mid - lo == hi - mid:
        # both pieces lie on one line, lo + 2 (mid - lo) g (the default (0, 0.5, 1): g itself)
        slope = 2.0 * (mid - lo)
        if slope != 1.0:
            g *= slope
        return g + lo if lo != 0.0 else g
    low = lo + (mid - lo) * (2.0 * g)
    high = mid + (hi - mid) * (2.0 * g - 1.0)
    return np.where(g < 0.5, low, high)


def lobe(base, exponent) -> np.ndarray:
    """sat(base)^exponent: the base is clamped to [0,1] first, so a negative base under a fractional
    exponent gives 0, never NaN (SHADING.md section 5). exponent > 0 (scalar or (N,)); large exponents
    underflow to 0 quietly."""
    return lobe_from_log(log_lobe_base(base), exponent)


def log_lobe_base(base) -> np.ndarray:
    """ln sat(base) (-inf where base <= 0): the part of sat(base)^k shared by every exponent k."""
    with np.errstate(divide="ignore"):
        return np.log(sat(base))


def lobe_from_log(log_base, exponent) -> np.ndarray:
    """exp(exponent ln sat(base)) = sat(base)^exponent for exponent > 0; -inf gives exactly 0 and
    0 (base 1) exactly 1, as the power does. numpy's SIMD exp and log together are ~2x faster than
    its scalar-loop power."""
    with np.errstate(under="ignore", over="ignore", invalid="ignore"):
        x = np.multiply(log_base, exponent)
        return np.exp(x, out=x)


def light_luminance_weight(c) -> np.ndarray:
    """sat(Y(c)): how strongly a light sample reaches this point, as a [0,1] weight (Gooch, Lake)."""
    return sat(luminance(c))


def active_lights(lights) -> list:
    """The lights that can add anything: colour x intensity not all zero.

    Accepts scene `Light`s (colour, intensity) or `LightSample`s (c).
    """
    out = []
    for light in lights or []:
        if hasattr(light, "c"):
            c = np.asarray(light.c)
        else:
            c = np.asarray(getattr(light, "colour", (1.0, 1.0, 1.0)), float) * float(getattr(light, "intensity", 1.0))
        if np.any(c != 0):
            out.append(light)
    return out


def check_exponent(value, what: str) -> None:
    """ValueError unless every exponent is finite and > 0 (SHADING.md section 5)."""
    arr = np.asarray(value)
    if arr.dtype.kind != "f":
        arr = arr.astype(np.float64)
    if arr.size and not (np.all(arr > 0) and np.all(arr < np.inf)):       # NaN fails both comparisons
        bad = arr[~(np.isfinite(arr) & (arr > 0))].ravel()[0]
        raise ValueError(f"{what}: exponent must be finite and > 0, got {bad!r}")
