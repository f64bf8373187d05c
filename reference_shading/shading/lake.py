"""Lake et al. 2000 cel shading: a 1D texture of flat colours indexed by sat(n.l) (SHADING.md section 4).

    t_i = sat(n.l_i);   L, s = lake_ramp(...)[nearest(t_i)]   (level, pseudo-specular band flag)
    diffuse_i = k_d L(t_i);   with "specular": diffuse_i (1 - a s(t_i)) + a s(t_i)
    I = sum_i c_i * (the above)

NEAREST filtering gives hard cel boundaries. Params (material.params):
- "levels": brightness of each band as a fraction of k_d, dark to lit, default [0.45, 1.0];
- "boundaries": the t where each band starts (len(levels) - 1 values, increasing, in (0,1)),
  default evenly spaced (i / len(levels)), so the shadow/lit boundary is at t = 0.5 for two levels;
- "specular_start": t from which the lit end becomes the pseudo-specular band, default 0.95;
- "specular_amount": a, how far those texels mix k_d toward white (1), default 0.75;
- "size": texels in the ramp, default 256. Texel j sits at t = j/(size-1) (ramp_lookup convention), so
  boundaries are quantised to 1/(2(size-1)); with an even size t = 0.5 falls exactly on a texel edge.
The highlight is view independent, as in the paper. A light whose c is 0 (shadowed, or black)
adds nothing; this model has no ambient term, so cast shadows are black unless the light casts none.
"""
from __future__ import annotations

import numpy as np

from .common import dot, sat
from .lambert import prepare
from .ramps import ramp_lookup
from .terms import active_lights

NAME = "lake"
TERMS = ("diffuse", "specular")


def params(material) -> dict:
    """Lake params with defaults filled in and checked; ValueError naming the material and key."""
    p = material.params
    name = material.name
    try:
        levels = [float(x) for x in p.get("levels", [0.45, 1.0])]
        k = len(levels)
        boundaries = [float(x) for x in p.get("boundaries", [i / k for i in range(1, k)])]
        start = float(p.get("specular_start", 0.95))
        amount = float(p.get("specular_amount", 0.75))
        size = int(p.get("size", 256))
    except (TypeError, ValueError):
        raise ValueError(f"material {name!r} params: lake levels/boundaries/specular_start/specular_amount/size "
                         f"must be numbers (lists for levels, boundaries)") from None
    if not levels or any(not np.isfinite(x) or x < 0 for x in levels):
        raise ValueError(f"material {name!r} params.levels: expected one or more finite values >= 0, got {levels}")
    if len(boundaries) != len(levels) - 1 or any(not 0.0 < b < 1.0 for b in boundaries) \
            or any(b1 <= b0 for b0, b1 in zip(boundaries, boundaries[1:])):
        raise ValueError(f"material {name!r} params.boundaries: expected {len(levels) - 1} increasing values "
                         f"in (0,1), got {boundaries}")
    if not 0.0 <= start <= 1.0:
        raise ValueError(f"material {name!r} params.specular_start: expected a value in [0,1], got {start}")
    if not 0.0 <= amount <= 1.0:
        raise ValueError(f"material {name!r} params.specular_amount: expected a value in [0,1], got {amount}")
    if size < 2:
        raise ValueError(f"material {name!r} params.size: expected >= 2 texels, got {size}")
    return {"levels": levels, "boundaries": boundaries, "specular_start": start,
            "specular_amount": amount, "size": size}


def validate_material(m) -> None:
    params(m)


def terms_needed(material, lights) -> frozenset:
    """diffuse when a light has colour; specular also when phong is on and specular_amount > 0."""
    if not active_lights(lights):
        return frozenset()
    p = params(material)
    if material.phong and p["specular_amount"] > 0:
        return frozenset({"diffuse", "specular"})
    return frozenset({"diffuse"})


def lake_ramp(levels=(0.45, 1.0), boundaries=None, specular_start=0.95, size=256) -> np.ndarray:
    """(size, 2) texture: column 0 the band level, column 1 the pseudo-specular flag (0 or 1).

    Texel j at t_j = j/(size-1) takes levels[number of boundaries <= t_j]; the flag is 1 where
    t_j >= specular_start.
    """
    levels = np.asarray(levels, dtype=np.float64)
    if boundaries is None:
        boundaries = [i / len(levels) for i in range(1, len(levels))]
    t = np.linspace(0.0, 1.0, size)
    band = np.searchsorted(np.asarray(boundaries, dtype=np.float64), t, side="right")
    return np.stack([levels[band], (t >= specular_start).astype(np.float64)], axis=1)


def cel_lookup(ramp, ndotl) -> np.ndarray:
    """(N,2) level and band flag at t = sat(n.l), NEAREST filtering."""
    return ramp_lookup(ramp, sat(ndotl), "nearest")


def diffuse_lake(k_d, texel) -> np.ndarray:
    """One light's flat band colour k_d L, (N,3)."""
    return k_d * texel[:, 0:1]


def specular_lake(base, texel, amount) -> np.ndarray:
    """Mix the band colour toward white in the pseudo-specular texels: base (1 - a s) + a s, (N,3)."""
    w = amount * texel[:, 1:2]
    return base * (1.0 - w) + w


def shade(surface, lights, ambient, up, material, terms) -> np.ndarray:
    """(N,3) linear RGB; only the terms in `terms`."""
    terms, dtype, n, amb, ls, k_d = prepare(surface, lights, ambient, terms, TERMS, NAME)
    out = np.zeros(n.shape, dtype=dtype)
    if not terms:
        return out
    p = params(material)
    ramp = lake_ramp(p["levels"], p["boundaries"], p["specular_start"], p["size"]).astype(dtype)
    for l, c in ls:
        texel = cel_lookup(ramp, dot(n, l))
        col = diffuse_lake(k_d, texel) if "diffuse" in terms else np.zeros(n.shape, dtype=dtype)
        if "specular" in terms:
            col = specular_lake(col, texel, p["specular_amount"])
        out = out + c * col
    return out
