"""Lake et al. 2000 cel shading: a 1D texture of flat colours indexed by sat(n.l) (SHADING.md section 4).

    t = sat(sum_i Y(c_i) sat(n.l_i))      (= sat(n.l) for one white light of intensity 1)
    L, s = lake_ramp(...)[nearest(t)]     (band level, pseudo-specular band flag)
    I = k_d L(t);   with "specular": I (1 - a s(t)) + a s(t)

NEAREST filtering gives hard cel boundaries. Params (material.params):
- "levels": brightness of each band as a fraction of k_d, dark to lit, default [0.45, 1.0];
- "boundaries": the t where each band starts (len(levels) - 1 values, increasing, in (0,1)),
  default evenly spaced (i / len(levels)), so the shadow/lit boundary is at t = 0.5 for two levels;
- "specular_start": t from which the lit end becomes the pseudo-specular band, default 0.95;
- "specular_amount": a, how far those texels mix k_d toward white (1), default 0.75;
- "size": texels in the ramp, default 256. Texel j covers [j/size, (j+1)/size) and takes the band of
  its centre (j + 0.5)/size (a 1-D texture read with nearest filtering, ramp_lookup's convention), so
  boundaries move to the nearest texel edge, by at most 1/(2 size); with an even size t = 0.5 is a
  texel edge.
The highlight is view independent, as in the paper. The bands are flat colours of k_d, so light
colours enter only through their Rec. 709 luminance Y(c_i) (which holds intensity, attenuation and
shadow visibility): a point in cast shadow, or a scene without lights, gets the darkest band, never
black. Several lights add up their luminance-weighted sat(n.l) before the lookup.
"""
from __future__ import annotations

import numpy as np

from .common import dot, sat
from .lambert import prepare
from .ramps import ramp_lookup
from .terms import active_lights, luminance

NAME = "lake"
TERMS = ("diffuse", "specular")
MAX_SIZE = 65536          # ramp texels: more is no finer at float32 and only costs memory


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
        size = float(p.get("size", 256))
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
    if not (np.isfinite(size) and size == int(size) and 2 <= size <= MAX_SIZE):
        raise ValueError(f"material {name!r} params.size: expected a whole number of texels in [2, {MAX_SIZE}], "
                         f"got {p.get('size')!r}")
    size = int(size)
    return {"levels": levels, "boundaries": boundaries, "specular_start": start,
            "specular_amount": amount, "size": size}


def validate_material(m) -> None:
    params(m)


def terms_needed(material, lights) -> frozenset:
    """diffuse always (unlit is the darkest band); specular when a light has colour, phong is on and
    specular_amount > 0 (with no light t = 0 and the band at the lit end is never reached)."""
    p = params(material)
    if active_lights(lights) and material.phong and p["specular_amount"] > 0:
        return frozenset({"diffuse", "specular"})
    return frozenset({"diffuse"})


def lake_ramp(levels=(0.45, 1.0), boundaries=None, specular_start=0.95, size=256) -> np.ndarray:
    """(size, 2) texture: column 0 the band level, column 1 the pseudo-specular flag (0 or 1).

    Texel j, centred at t_j = (j + 0.5)/size, takes levels[number of boundaries <= t_j]; the flag is
    1 where t_j >= specular_start.
    """
    levels = np.asarray(levels, dtype=np.float64)
    if boundaries is None:
        boundaries = [i / len(levels) for i in range(1, len(levels))]
    t = (np.arange(size) + 0.5) / size
    band = np.searchsorted(np.asarray(boundaries, dtype=np.float64), t, side="right")
    return np.stack([levels[band], (t >= specular_start).astype(np.float64)], axis=1)


def cel_index(n, lights) -> np.ndarray:
    """t = sat(sum_i Y(c_i) sat(n.l_i)) in [0,1], (N,); 0 with no light."""
    t = np.zeros(len(n), dtype=n.dtype)
    for l, c in lights:
        t = t + luminance(c) * sat(dot(n, l))
    return sat(t)


def cel_lookup(ramp, t) -> np.ndarray:
    """(N,2) band level and pseudo-specular flag at t, NEAREST filtering (hard cel edges)."""
    return ramp_lookup(ramp, t, "nearest")


def diffuse_lake(k_d, texel) -> np.ndarray:
    """The flat band colour k_d L, (N,3)."""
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
    texel = cel_lookup(ramp, cel_index(n, ls))
    out = diffuse_lake(k_d, texel) if "diffuse" in terms else out
    if "specular" in terms:
        out = specular_lake(out, texel, p["specular_amount"])
    return out
