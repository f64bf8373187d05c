"""Half Lambert (Valve): I = k_d (a(n) + sum_i c_i (0.5 n.l_i + 0.5)^2) (SHADING.md section 4).

Never black on the side away from the light except exactly opposite it (n.l = -1).
"""
from __future__ import annotations

import numpy as np

from .common import dot
from .lambert import ambient_term, shade_ambient_diffuse, terms_needed, validate_material  # noqa: F401  (as Lambert)
from .terms import half_lambert

NAME = "half_lambert"
TERMS = ("ambient", "diffuse")


def diffuse_half_lambert(n, lights) -> np.ndarray:
    """sum_i c_i h_i^2, h_i = sat(0.5 n.l_i + 0.5), (N,3)."""
    total = np.zeros(n.shape, dtype=n.dtype)
    for l, c in lights:
        h = half_lambert(dot(n, l))
        total = total + c * (h * h)[:, None]
    return total


def shade(surface, lights, ambient, up, material, terms) -> np.ndarray:
    """(N,3) linear RGB; only the terms in `terms`."""
    return shade_ambient_diffuse(surface, lights, ambient, terms, TERMS, NAME, ambient_term, diffuse_half_lambert)
