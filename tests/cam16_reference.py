"""CAM16-UCS computed for the tests by a path independent of readkit.colour's call.

colour-science's XYZ_to_CAM16 takes XYZ and XYZ_w on the 0–100 scale with no hidden scaling;
JMh_CAM16_to_CAM16UCS then gives J'a'b'. readkit.colour uses XYZ_to_CAM16UCS, which scales its
input itself: comparing the two catches a colour-scale mix-up (1 vs 100) in either direction.
Viewing conditions as readkit.colour documents: D65 white of the sRGB matrix (Y_w = 100),
L_A = 64 cd/m², Y_b = 20, average surround, illuminant discounted.
"""
import colour
import numpy as np

M = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])


def cam16ucs(rgb_linear) -> np.ndarray:
    rgb = np.asarray(rgb_linear, float)
    xyz = np.stack([M[i, 0] * rgb[..., 0] + M[i, 1] * rgb[..., 1] + M[i, 2] * rgb[..., 2] for i in range(3)], -1)
    with colour.domain_range_scale("reference"), np.errstate(all="ignore"):
        spec = colour.XYZ_to_CAM16(xyz * 100.0, M.sum(axis=1) * 100.0, 64.0, 20.0,
                                   colour.VIEWING_CONDITIONS_CAM16["Average"], discount_illuminant=True)
        jmh = np.stack([spec.J, spec.M, spec.h], axis=-1)
        out = colour.JMh_CAM16_to_CAM16UCS(jmh)
    return np.nan_to_num(np.asarray(out, float), nan=0.0)
