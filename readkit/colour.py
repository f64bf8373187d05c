"""Perceptual colour, in one scale everywhere.

Input is always **linear RGB (sRGB primaries, D65) in [0,1]** as (..., 3) float arrays; HDR values
above 1 are allowed, negative ones are clipped to 0 (colour-science would pass them silently).
Every perceptual space is returned on a common **0–100 lightness scale**:

- ``"cam16ucs"`` (default): CAM16-UCS J', a', b' (Li et al. 2017), the values of colour-science
  ``XYZ_to_CAM16UCS`` called with XYZ and XYZ_w both ×100, the D65 white, L_A = 64 cd/m², Y_b = 20,
  average surround, illuminant discounted so that white is neutral (a', b' ≈ 0; without discounting
  it lands at about (-1.9, -1.1)); computed by `xyz_to_cam16ucs` here (faster; see the note there
  on colour-science's extra ×100).
- ``"oklab"``: Oklab (Ottosson 2020) ×100, so L in 0–100 like the others. Fast.
- ``"cielab"``: CIE L*a*b* (D65), for comparison.

ΔE in any of them is the Euclidean distance (a UCS distance; CIEDE2000 compresses large
differences such as RED vs BLU, ANALYZERS.md).
"""
from __future__ import annotations

import numpy as np

from reference_shading.colour import linear_to_srgb, srgb_to_linear  # noqa: F401  (re-exported)

SPACES = ("cam16ucs", "oklab", "cielab")
SPACE_LABEL = {"cam16ucs": "CAM16-UCS", "oklab": "Oklab×100", "cielab": "CIELAB"}

# sRGB (IEC 61966-2-1) linear RGB -> XYZ, D65, Y of white = 1.
_M_RGB_TO_XYZ = np.array([[0.4124, 0.3576, 0.1805],
                          [0.2126, 0.7152, 0.0722],
                          [0.0193, 0.1192, 0.9505]])
_XYZ_W = _M_RGB_TO_XYZ.sum(axis=1)            # white of this matrix, so white maps exactly to neutral

# Rec. 709 luminance weights: grayscale "value alone" view.
LUMA = _M_RGB_TO_XYZ[1]


def _matrix_rows(rgb: np.ndarray, m: np.ndarray) -> np.ndarray:
    """rgb (...,3) times m^T, written elementwise (BLAS is slower per pixel and not deterministic)."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return np.stack([m[i, 0] * r + m[i, 1] * g + m[i, 2] * b for i in range(3)], axis=-1)


def linear_rgb_to_xyz(rgb) -> np.ndarray:
    """Linear sRGB (...,3) -> CIE XYZ with Y(white) = 1; negatives and NaN clipped to 0 first."""
    rgb = np.clip(np.nan_to_num(np.asarray(rgb, dtype=np.float64), nan=0.0, posinf=1e6), 0.0, None)
    return _matrix_rows(rgb, _M_RGB_TO_XYZ)


def luminance(rgb) -> np.ndarray:
    """Relative luminance Y in [0,1] of linear sRGB."""
    return linear_rgb_to_xyz(rgb)[..., 1]


def to_perceptual(rgb, space: str = "cam16ucs") -> np.ndarray:
    """Linear sRGB (...,3) -> (J, a, b) in `space`, lightness on a 0–100 scale (see module doc)."""
    if space not in SPACES:
        raise ValueError(f"colour space {space!r}: expected one of {', '.join(SPACES)}")
    xyz = linear_rgb_to_xyz(rgb)
    shape = xyz.shape
    flat = xyz.reshape(-1, 3)
    if flat.shape[0] == 0:
        return np.zeros(shape)
    if space == "cam16ucs":
        with np.errstate(all="ignore"):
            out = xyz_to_cam16ucs(flat * 100.0)
        return np.nan_to_num(out, nan=0.0).reshape(shape)   # black: J'=0, hue arbitrary
    import colour  # imported lazily: colour-science costs ~1 s to import

    with np.errstate(all="ignore"):
        if space == "oklab":
            out = colour.XYZ_to_Oklab(flat) * 100.0
        else:
            out = colour.XYZ_to_Lab(flat, illuminant=_xy_of(_XYZ_W))
    out = np.nan_to_num(np.asarray(out, dtype=np.float64), nan=0.0)   # black: J'=0, hue arbitrary
    return out.reshape(shape)


# CAM16-UCS in numpy, written out for speed: colour-science's XYZ_to_CAM16UCS adds ~0.4 ms a call
# and ~0.6 µs a pixel (hue quadrature, brightness, saturation, domain-range checks this does not need);
# the audit converts ~3.8 million pixels (benchmarks/README.md, issue 6 item 3). Same formulas, same
# order of operations and the same inputs as the call it replaces,
#     colour.XYZ_to_CAM16UCS(XYZ, XYZ_w=_XYZ_W * 100, L_A=64, Y_b=20, surround=CAM16 "Average",
#                            discount_illuminant=True)
# with XYZ = 100 × XYZ(Y of white = 1); tests/test_colour_cam16.py holds it to that call (1e-12).
# NOTE: under colour-science's default "reference" domain-range scale XYZ_to_CAM16UCS multiplies XYZ
# and XYZ_w by 100 once more, so the adapting white has Y_w = 10,000 with Y_b = 20 (n = 0.002, not 0.2).
# That is what readkit has always computed (and its thresholds were calibrated on); _CAM16_SCALE keeps it.
_M16 = np.array([[0.401288, 0.650173, -0.051461],
                 [-0.250268, 1.204414, 0.045854],
                 [-0.002079, 0.048952, 0.953127]])     # CAT16 (Li et al. 2017)
_CAM16_SCALE = 100.0                                   # colour-science's domain-range scaling, see above
_CAM16_L_A, _CAM16_Y_B = 64.0, 20.0                    # cd/m², relative background luminance
_CAM16_C, _CAM16_N_C = 0.69, 1.0                       # "Average" surround (F = 1; D = 1: discounted)
_UCS_C1, _UCS_C2 = 0.007, 0.0228                       # CAM02-UCS coefficients (K_L = 1), Luo et al. 2006


def _spow(a, p):
    """Signed power sign(a)·|a|^p, as colour-science's spow."""
    return np.sign(a) * np.abs(a) ** p


def _post_adaptation(rgb_c, f_l):
    """CAM16 post-adaptation non-linear response compression (forward)."""
    f = _spow(f_l * np.abs(rgb_c) / 100, 0.42)
    return (400 * np.sign(rgb_c) * f) / (27.13 + f) + 0.1


def _cam16_conditions():
    """The viewing-condition constants: D_RGB (3,), F_L, N_bb = N_cb, z, n, A_w."""
    xyz_w = _XYZ_W * 100.0 * _CAM16_SCALE
    y_w = xyz_w[1]
    rgb_w = _M16 @ xyz_w
    d_rgb = 1.0 * y_w / rgb_w + 1 - 1.0                       # D = 1 (illuminant discounted)
    l_a = _CAM16_L_A
    k = 1 / (5 * l_a + 1)
    k4 = k ** 4
    f_l = 0.2 * k4 * (5 * l_a) + 0.1 * (1 - k4) ** 2 * _spow(5 * l_a, 1 / 3)
    n = _CAM16_Y_B / y_w
    n_bb = 0.725 * _spow(1 / n, 0.2)
    z = 1.48 + np.sqrt(n)
    r, g, b = _post_adaptation(d_rgb * rgb_w, f_l)
    a_w = (2 * r + g + (1 / 20) * b - 0.305) * n_bb
    return d_rgb, f_l, n_bb, z, n, a_w


_CAM16 = _cam16_conditions()


def xyz_to_cam16ucs(xyz100: np.ndarray) -> np.ndarray:
    """CIE XYZ (N,3) on the 0–100 scale (Y of white = 100) -> CAM16-UCS J', a', b' (N,3).

    CAM16 (Li et al. 2017) forward model steps 1–9 for J, M and h only, then CAM16-UCS (Luo et al.
    2006 CAM02-UCS coefficients): J' = 1.7 J / (1 + 0.007 J), M' = ln(1 + 0.0228 M) / 0.0228,
    a' = M' cos h, b' = M' sin h. Viewing conditions and scale: see the comment above."""
    d_rgb, f_l, n_bb, z, n, a_w = _CAM16
    x = np.asarray(xyz100, dtype=np.float64) * _CAM16_SCALE
    x0, x1, x2 = x[..., 0], x[..., 1], x[..., 2]
    m = _M16
    r = _post_adaptation(d_rgb[0] * (m[0, 0] * x0 + m[0, 1] * x1 + m[0, 2] * x2), f_l)
    g = _post_adaptation(d_rgb[1] * (m[1, 0] * x0 + m[1, 1] * x1 + m[1, 2] * x2), f_l)
    b = _post_adaptation(d_rgb[2] * (m[2, 0] * x0 + m[2, 1] * x1 + m[2, 2] * x2), f_l)
    a_ = r - 12 * g / 11 + b / 11
    b_ = (r + g - 2 * b) / 9
    h = np.degrees(np.arctan2(b_, a_)) % 360
    e_t = 1 / 4 * (np.cos(2 + h * np.pi / 180) + 3.8)
    A = (2 * r + g + (1 / 20) * b - 0.305) * n_bb
    J = 100 * _spow(A / a_w, _CAM16_C * z)
    t = ((50000 / 13) * _CAM16_N_C * n_bb) * (e_t * _spow(a_ ** 2 + b_ ** 2, 0.5) / (r + g + 21 * b / 20))
    C = _spow(t, 0.9) * _spow(J / 100, 0.5) * _spow(1.64 - 0.29 ** n, 0.73)
    M = C * _spow(f_l, 0.25)
    J_p = ((1 + 100 * _UCS_C1) * J) / (1 + _UCS_C1 * J)
    M_p = (1 / _UCS_C2) * np.log1p(_UCS_C2 * M)
    h_r = np.radians(h)
    return np.stack([J_p, M_p * np.cos(h_r), M_p * np.sin(h_r)], axis=-1)


def _xy_of(xyz) -> np.ndarray:
    return np.asarray(xyz[:2]) / np.sum(xyz)


def delta_e(p, q) -> np.ndarray:
    """Euclidean distance of two (...,3) perceptual colours (ΔE in the space they are in)."""
    d = np.asarray(p, float) - np.asarray(q, float)
    return np.sqrt(d[..., 0] ** 2 + d[..., 1] ** 2 + d[..., 2] ** 2)


def chroma(jab) -> np.ndarray:
    """Chroma sqrt(a² + b²)."""
    jab = np.asarray(jab, float)
    return np.hypot(jab[..., 1], jab[..., 2])


def hue_angle(jab) -> np.ndarray:
    """Hue angle in degrees [0, 360) from (a, b). Undefined (arbitrary) at zero chroma."""
    jab = np.asarray(jab, float)
    return np.degrees(np.arctan2(jab[..., 2], jab[..., 1])) % 360.0


def circular_mean_hue(jab, weights=None, chroma_floor: float = 2.0):
    """Chroma-weighted circular mean hue (degrees) and circular spread (degrees).

    Pixels with chroma below `chroma_floor` are dropped (hue undefined near the achromatic axis).
    Returns (mean, spread, n_used); mean and spread are NaN when no pixel is chromatic — the caller
    reports that as "incomplete".
    """
    jab = np.asarray(jab, float).reshape(-1, 3)
    c = chroma(jab)
    w = c if weights is None else c * np.asarray(weights, float).reshape(-1)
    keep = c >= chroma_floor
    if not np.any(keep) or w[keep].sum() <= 0:
        return float("nan"), float("nan"), 0
    h = np.radians(hue_angle(jab[keep]))
    wk = w[keep]
    x = np.sum(wk * np.cos(h)) / wk.sum()
    y = np.sum(wk * np.sin(h)) / wk.sum()
    r = np.hypot(x, y)
    mean = float(np.degrees(np.arctan2(y, x)) % 360.0)
    spread = float(np.degrees(np.sqrt(max(-2.0 * np.log(max(r, 1e-12)), 0.0))))
    return mean, spread, int(keep.sum())


def hue_difference(h1, h2) -> np.ndarray:
    """Signed smallest angle h1 - h2 in degrees, in (-180, 180]."""
    d = (np.asarray(h1, float) - np.asarray(h2, float) + 180.0) % 360.0 - 180.0
    return np.where(d == -180.0, 180.0, d)


# Hue angles (CAM16-UCS, degrees) of the poles a style reads as warm and cool: the hue of a saturated
# orange-red and of a saturated blue. "Warmth" of a hue = cos(h - warm pole) (ANALYZERS.md: RED warm,
# BLU cool; shadows cool).
def warmth(hue_deg, space: str = "cam16ucs") -> np.ndarray:
    """+1 at the warm pole (orange-red), -1 at the cool pole (blue), by angular distance."""
    warm = _pole_hue((1.0, 0.25, 0.0), space)
    cool = _pole_hue((0.0, 0.2, 1.0), space)
    h = np.radians(np.asarray(hue_deg, float))
    # project on the warm-cool axis: the direction from the cool pole to the warm pole
    axis = np.array([np.cos(np.radians(warm)) - np.cos(np.radians(cool)),
                     np.sin(np.radians(warm)) - np.sin(np.radians(cool))])
    axis /= np.hypot(*axis)
    return np.cos(h) * axis[0] + np.sin(h) * axis[1]


_POLES: dict = {}


def _pole_hue(rgb, space):
    key = (rgb, space)
    if key not in _POLES:
        _POLES[key] = float(hue_angle(to_perceptual(np.array(rgb), space)))
    return _POLES[key]


CVD_KINDS = ("protan", "deutan", "tritan")
_MACHADO = {"protan": "Protanomaly", "deutan": "Deuteranomaly", "tritan": "Tritanomaly"}


def simulate_cvd(rgb, kind: str, severity: float = 1.0) -> np.ndarray:
    """Machado et al. 2009 colour-vision-deficiency simulation, applied in linear RGB, clipped to [0,1]."""
    if kind not in _MACHADO:
        raise ValueError(f"cvd kind {kind!r}: expected one of {', '.join(CVD_KINDS)}")
    import colour

    m = colour.matrix_cvd_Machado2009(_MACHADO[kind], float(severity))
    rgb = np.clip(np.nan_to_num(np.asarray(rgb, float)), 0.0, None)
    return np.clip(_matrix_rows(rgb, m), 0.0, 1.0)


def grayscale(rgb) -> np.ndarray:
    """Value alone: luminance replicated to three channels (linear)."""
    y = luminance(rgb)
    return np.stack([y, y, y], axis=-1)
