"""Half Lambert (Valve): I = k_d (a(n) + sum_i c_i (0.5 n.l_i + 0.5)^2) (SHADING.md section 4).

Never black on the side away from the light except exactly opposite it (n.l = -1).
"""
from __future__ import annotations

import numpy as np

from .ambient import ambient_cube
from .common import dot
from .lambert import prepare
from .terms import active_lights, half_lambert

NAME = "half_lambert"
TERMS = ("ambient", "diffuse")


def validate_material(m) -> None:
    """Nothing beyond the albedo, which the renderer resolves."""


def terms_needed(material, lights) -> frozenset:
    """ambient always (the renderer drops it for a black cube); diffuse when a light has colour."""
    return frozenset({"ambient", "diffuse"} if active_lights(lights) else {"ambient"})


def ambient_term(n, ambient) -> np.ndarray:
    """a(n), (N,3)."""
    return ambient_cube(n, ambient)


def diffuse_half_lambert(n, lights) -> np.ndarray:
    """sum_i c_i h_i^2, h_i = sat(0.5 n.l_i + 0.5), (N,3)."""
    total = np.zeros(n.shape, dtype=n.dtype)
    for l, c in lights:
        h = half_lambert(dot(n, l))
        total = total + c * (h * h)[:, None]
    return total


def shade(surface, lights, ambient, up, material, terms) -> np.ndarray:
    """(N,3) linear RGB; only the terms in `terms`."""
    terms, dtype, n, amb, ls, k_d = prepare(surface, lights, ambient, terms, TERMS, NAME)
    acc = ambient_term(n, amb) if "ambient" in terms else None
    if "diffuse" in terms:
        d = diffuse_half_lambert(n, ls)
        acc = d if acc is None else acc + d
    return k_d * acc if acc is not None else np.zeros(n.shape, dtype=dtype)
