"""Gooch et al. 1998 cool-to-warm shading (SHADING.md section 4), as the paper writes it.

    t = (1 + n.l_0) / 2                (key light = the first light given)
    k_cool = (0, 0, b) + alpha k_d,   k_warm = (y, y, 0) + beta k_d
    I = t k_warm + (1 - t) k_cool     (warm faces the light)

The tone follows the normal alone: the key light gives only its direction l_0, not its colour or
brightness, and cast shadows do not enter (the cool colour already is the shadow side; the paper
reserves extreme darks for edge lines). A scene with no light is fully cool (t = 0).
Params (material.params): b = 0.4, y = 0.4, alpha = 0.2, beta = 0.6, and
key_light_weight = false. The one deviation, an option for rigs whose key light dims or casts
shadows: key_light_weight = true scales the tone by that light's luminance weight,
t = w_0 (1 + n.l_0) / 2 with w_0 = sat(Y(c_0)) (Rec. 709 Y of c_0, which holds intensity,
attenuation and shadow visibility), so a point in the key light's cast shadow is fully cool.
No ambient term.
"""
from __future__ import annotations

import numpy as np

from .common import dot
from .lambert import prepare
from .terms import light_luminance_weight

NAME = "gooch"
TERMS = ("diffuse",)
DEFAULTS = {"b": 0.4, "y": 0.4, "alpha": 0.2, "beta": 0.6}


def params(material) -> dict:
    """The Gooch constants and key_light_weight from material.params, defaults filled; ValueError
    for non-numbers and a non-boolean key_light_weight."""
    out = dict(DEFAULTS)
    for key in DEFAULTS:
        if key in material.params:
            value = material.params[key]
            try:
                out[key] = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"material {material.name!r} params.{key}: expected a number, "
                                 f"got {value!r}") from None
            if isinstance(value, bool) or not np.isfinite(out[key]) or out[key] < 0:
                raise ValueError(f"material {material.name!r} params.{key}: expected a finite number >= 0, "
                                 f"got {value!r}")
    out["key_light_weight"] = material.params.get("key_light_weight", False)
    if not isinstance(out["key_light_weight"], bool):
        raise ValueError(f"material {material.name!r} params.key_light_weight: expected true or false, "
                         f"got {out['key_light_weight']!r}")
    return out


def validate_material(m) -> None:
    params(m)


def terms_needed(material, lights) -> frozenset:
    """Always the one term (with no light the result is the cool colour, not black)."""
    return frozenset({"diffuse"})


def gooch_tone(n, lights, key_light_weight=False) -> np.ndarray:
    """t = (1 + n.l_0) / 2 in [0,1] for the first light (times sat(Y(c_0)) with key_light_weight);
    0 with no light. (N,)"""
    if not lights:
        return np.zeros(len(n), dtype=n.dtype)
    l, c = lights[0]
    t = np.clip(0.5 * (1.0 + dot(n, l)), 0.0, 1.0)
    return light_luminance_weight(c) * t if key_light_weight else t


def diffuse_gooch(n, lights, k_d, b=0.4, y=0.4, alpha=0.2, beta=0.6, key_light_weight=False) -> np.ndarray:
    """I = t k_warm + (1 - t) k_cool, (N,3)."""
    t = gooch_tone(n, lights, key_light_weight)[:, None]
    cool = alpha * k_d + np.asarray((0.0, 0.0, b), dtype=k_d.dtype)
    warm = beta * k_d + np.asarray((y, y, 0.0), dtype=k_d.dtype)
    return t * warm + (1.0 - t) * cool


def shade(surface, lights, ambient, up, material, terms) -> np.ndarray:
    """(N,3) linear RGB; only the terms in `terms`."""
    terms, dtype, n, amb, ls, k_d = prepare(surface, lights, ambient, terms, TERMS, NAME)
    if "diffuse" not in terms:
        return np.zeros(n.shape, dtype=dtype)
    p = params(material)
    return diffuse_gooch(n, ls, k_d, p["b"], p["y"], p["alpha"], p["beta"], p["key_light_weight"])
