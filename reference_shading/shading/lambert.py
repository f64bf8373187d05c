"""Lambert: I = k_d (a(n) + sum_i c_i sat(n.l_i)) (SHADING.md section 4).

The baseline that "goes to black" in shadow: with no ambient term and n.l < 0 the result is 0.
"""
from __future__ import annotations

import numpy as np

from .ambient import ambient_cube
from .common import dot, sat
from .terms import active_lights, float_dtype, surface_normal

NAME = "lambert"
TERMS = ("ambient", "diffuse")


def validate_material(m) -> None:
    """Nothing beyond the albedo, which the renderer resolves."""


def terms_needed(material, lights) -> frozenset:
    """ambient always (the renderer drops it for a black cube); diffuse when a light has colour."""
    return frozenset({"ambient", "diffuse"} if active_lights(lights) else {"ambient"})


def ambient_term(n, ambient) -> np.ndarray:
    """a(n), (N,3)."""
    return ambient_cube(n, ambient)


def diffuse_lambert(n, lights) -> np.ndarray:
    """sum_i c_i sat(n.l_i), (N,3)."""
    total = np.zeros(n.shape, dtype=n.dtype)
    for l, c in lights:
        total = total + c * sat(dot(n, l))[:, None]
    return total


def prepare(surface, lights, ambient, terms, model_terms, name):
    """Shared input handling for the simple models: checked terms, dtype, normal, cube, lights, k_d."""
    terms = frozenset(terms)
    unknown = terms - set(model_terms)
    if unknown:
        raise ValueError(f"{name} terms {sorted(unknown)}: expected a subset of {model_terms}")
    dtype = float_dtype(surface.n)
    n = surface_normal(surface, dtype)
    amb = np.asarray(getattr(ambient, "colours", ambient), dtype)
    ls = [(np.asarray(s.l, dtype), np.asarray(s.c, dtype)) for s in lights]
    return terms, dtype, n, amb, ls, np.asarray(surface.k_d, dtype)


def shade_ambient_diffuse(surface, lights, ambient, terms, model_terms, name, ambient_fn, diffuse_fn):
    """k_d (a(n) + diffuse): the shape Lambert and Half Lambert share; only the terms in `terms`."""
    terms, dtype, n, amb, ls, k_d = prepare(surface, lights, ambient, terms, model_terms, name)
    acc = ambient_fn(n, amb) if "ambient" in terms else None
    if "diffuse" in terms:
        d = diffuse_fn(n, ls)
        acc = d if acc is None else acc + d
    return k_d * acc if acc is not None else np.zeros(n.shape, dtype=dtype)


def shade(surface, lights, ambient, up, material, terms) -> np.ndarray:
    """(N,3) linear RGB; only the terms in `terms`."""
    return shade_ambient_diffuse(surface, lights, ambient, terms, TERMS, NAME, ambient_term, diffuse_lambert)
