"""CAM16-UCS computed for the tests by a path independent of readkit.colour's call.

colour-science's XYZ_to_CAM16 takes XYZ and XYZ_w on the 0–100 scale with no hidden scaling;
JMh_CAM16_to_CAM16UCS then gives J'a'b'. readkit.colour uses XYZ_to_CAM16UCS, which scales its
input itself: comparing the two catches a colour-scale mix-up (1 vs 100) in either direction.
Viewing conditions written out here from their sources, not read from readkit: the default is the
sRGB reference display (IEC 61966-2-1: white 80 cd/m²) in a dim room — Y_b = 20, L_A = 80 × 20 /
100 = 16 cd/m² (CIE 159's grey-world rule), CIE 159's "dim" surround (F = 0.9, c = 0.59,
N_c = 0.9) — D65 white of the sRGB matrix (Y_w = 100), illuminant discounted.
"""
import colour
import numpy as np

M = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
DIM = colour.appearance.InductionFactors_CIECAM02(F=0.9, c=0.59, N_c=0.9)
AVERAGE = colour.appearance.InductionFactors_CIECAM02(F=1.0, c=0.69, N_c=1.0)


def cam16ucs(rgb_linear, L_A: float = 16.0, Y_b: float = 20.0, surround=DIM) -> np.ndarray:
    rgb = np.asarray(rgb_linear, float)
    xyz = np.stack([M[i, 0] * rgb[..., 0] + M[i, 1] * rgb[..., 1] + M[i, 2] * rgb[..., 2] for i in range(3)], -1)
    with colour.domain_range_scale("reference"), np.errstate(all="ignore"):
        spec = colour.XYZ_to_CAM16(xyz * 100.0, M.sum(axis=1) * 100.0, L_A, Y_b, surround,
                                   discount_illuminant=True)
        jmh = np.stack([spec.J, spec.M, spec.h], axis=-1)
        out = colour.JMh_CAM16_to_CAM16UCS(jmh)
    return np.nan_to_num(np.asarray(out, float), nan=0.0)


def srgb8_to_linear(hex_colour: str) -> np.ndarray:
    """'#RRGGBB' -> linear RGB by the IEC 61966-2-1 curve, written out (not readkit's)."""
    c = np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)]) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
