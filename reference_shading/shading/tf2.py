"""TF2 character lighting (Mitchell, Francke, Eng, NPAR 2007), in two variants (SHADING.md sections 1-2).

variant "engine" (default): the Source SDK 2013 skin pixel shader.
    h_i = sat(0.5 n.l_i + 0.5);  w_i = 2 ramp(h_i) with a warp ramp, else h_i^2
    diffuse = k_d [a(n) + sum_i c_i w_i]
    spec_i = c_i sat(n.l_i) sat(l_i.r_v)^k_spec;   rim_i = c_i sat(n.l_i) sat(l_i.r_v)^k_rim
    f = sat(1 - n.v);  f_r = f^4;  f_s = fresnel ranges (min, mid, max) of g = f^2
    S = (sum_i spec_i) k_s f_s phong_boost;  R = (sum_i rim_i) k_r f_r;  S' = max(S, R) (after the sums)
    S' += a(v) rim_boost sat(f_r k_r (n.u));   I = S' phong_tint + diffuse

variant "paper": the equation as printed.
    I = k_d [a(n) + sum_i c_i w((alpha n.l_i + beta)^gamma)]
      + sum_i c_i k_s max(f_s (v.r_i)^k_spec, f_r k_r (v.r_i)^k_rim)
      + sat(n.u) f_r k_r a(v)
    with (alpha, beta, gamma) = material.half_lambert; the half-Lambert value is clamped to [0,1]
    before the power (no NaN), gamma is applied before the warp as in the paper's eq. 1 (the two
    orders agree for gamma = 1, the TF2 setting, and with no ramp, where w(x) = x);
    k_s (the specular mask) multiplies both lobes inside the sum, as printed, so a zero mask also
    removes the per-light rim (the dedicated rim, which has no k_s, stays);
    f_s is the paper's "artist-tuned Fresnel": in TF2 the artists tune it with the material's
    fresnel_ranges (min, mid, max), so f_s = the same ranges formula as the engine's (SHADING.md
    section 2); the default (0, 0.5, 1) gives f_s = sat(1 - n.v)^2;
    f_r = sat(1 - n.v)^4; the spec/rim bases v.r_i are clamped to [0,1]; the dedicated rim's n.u is
    clamped to >= 0 (sat), so light from the ambient cube never subtracts below the horizon.
    Paper and engine share the material's scalars: phong_boost multiplies the spec lobe (inside the
    max) and phong_tint the view-dependent and dedicated-rim parts, rim_boost the dedicated rim; at
    their defaults (1, white, 1) this is exactly the printed equation.

Both: k_rim = max(rim_exponent, 1); k_spec > 0 (ValueError otherwise); every light given is used
(no 4-light cap). Each term is a module-level pure function; `shade` calls only those in `terms`.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..scene import TF2_VARIANTS
from .ambient import ambient_cube
from .common import dot, dot_with, normalize, sat
from .ramps import check_ramp, ramp_lookup, scaled
from .terms import (active_lights, as_rgb, check_exponent, float_dtype, fresnel_ranges, half_lambert,
                    lobe, lobe_from_log, log_lobe_base, reflect_dot, rim_fresnel, surface_normal)

NAME = "tf2"
TERMS = ("ambient", "diffuse", "specular", "rim", "dedicated_rim")
# Material fields `shade` also takes per sample: phong_boost as an (N,) array, fresnel_ranges as three
# (N,) arrays. The renderer uses this to shade materials that differ only there in one call.
PER_SAMPLE_PARAMS = ("phong_boost", "fresnel_ranges")


# ---------------------------------------------------------------- validation and the plan's view

def validate_material(m) -> None:
    """ValueError naming the material and field for anything the model cannot shade."""
    if m.variant not in TF2_VARIANTS:
        raise ValueError(f"material {m.name!r} variant {m.variant!r}: expected one of {TF2_VARIANTS}")
    check_exponent(m.exponent, f"material {m.name!r} exponent")
    if not np.isfinite(float(m.rim_exponent)):
        raise ValueError(f"material {m.name!r} rim_exponent: expected a finite number, got {m.rim_exponent!r}")
    if len(tuple(m.fresnel_ranges)) != 3:
        raise ValueError(f"material {m.name!r} fresnel_ranges: expected (min, mid, max), got {m.fresnel_ranges!r}")
    hl = tuple(m.half_lambert)
    if len(hl) != 3:
        raise ValueError(f"material {m.name!r} half_lambert: expected (alpha, beta, gamma), got {m.half_lambert!r}")
    check_exponent(hl[2], f"material {m.name!r} half_lambert gamma")
    if m.warp is not None:
        check_ramp(m.warp, f"material {m.name!r} warp")


def _nonzero_mask(constant, texture) -> bool:
    """A texture overrides the constant beside it (scene.Material); the mask is read from channel 0."""
    if texture is not None:
        tex = np.asarray(texture)
        return bool(np.any((tex[..., 0] if tex.ndim == 3 else tex) != 0))
    return float(constant) != 0.0


def terms_needed(material, lights) -> frozenset:
    """The terms this material can make non-zero under these lights (scene Lights or LightSamples).

    ambient is always listed (the renderer drops it when the scene's cube is black); diffuse, specular
    and rim need a light with non-zero colour; specular needs phong on, phong_boost != 0 and a
    non-zero specular mask (the texture's first channel when there is one, else the constant); rim needs
    rim on and rim_mask != 0, and in the paper variant (where k_s multiplies the rim lobe too) a
    non-zero specular mask; dedicated_rim needs rim on, rim_mask != 0 and rim_boost != 0. A black
    phong_tint removes all three.
    """
    terms = {"ambient"}
    lit = bool(active_lights(lights))
    if lit:
        terms.add("diffuse")
    tint_on = bool(np.any(np.asarray(material.phong_tint, float) != 0))
    k_s_on = _nonzero_mask(material.specular_mask, material.specular_mask_texture)
    spec_on = material.phong and float(material.phong_boost) != 0.0 and k_s_on
    rim_on = material.rim and float(material.rim_mask) != 0.0
    if tint_on and lit and spec_on:
        terms.add("specular")
    if tint_on and lit and rim_on and (k_s_on or material.variant != "paper"):
        terms.add("rim")
    if tint_on and rim_on and float(material.rim_boost) != 0.0:
        terms.add("dedicated_rim")
    return frozenset(terms)


# ---------------------------------------------------------------- terms shared by both variants

class LightGeometry(NamedTuple):
    """One light as the terms see it: c (N,3), n.l (N,), l.r_v = v.r_l (N,), and from them the
    shared parts of the spec and rim lobes, lit = sat(n.l) and log_base = ln sat(l.r_v), so that
    sat(n.l) sat(l.r_v)^k = lit exp(k log_base) costs one exp per exponent (None if not needed)."""

    c: np.ndarray
    ndotl: np.ndarray
    ldotr: np.ndarray | None
    lit: np.ndarray | None = None
    log_base: np.ndarray | None = None


def light_geometry(n, v, lights, ndotv, reflection=True, view_dir=None) -> list:
    """Per light the dot products every term shares, computed once: n.l and, with `reflection`,
    l.r_v = 2 (n.l)(n.v) - v.l (equal to v.r_l, SHADING.md section 2), sat(n.l) and ln sat(l.r_v).
    lights: (l, c) or (l, c, direction) with direction the (3,) l every sample shares (or None);
    view_dir likewise for v. Shared directions give the same values from fewer products."""
    out = []
    twice_ndotv = 2.0 * ndotv if reflection and lights else None
    for light in lights:
        l, c = light[0], light[1]
        direction = light[2] if len(light) > 2 else None
        ndotl = dot(n, l) if direction is None else dot_with(n, direction)
        if not reflection:
            out.append(LightGeometry(c, ndotl, None))
            continue
        if direction is not None and view_dir is not None:
            vdotl = dot_with(np.asarray(view_dir)[None, :], direction)[0]     # one row: a scalar
        elif direction is not None:
            vdotl = dot_with(v, direction)
        else:
            vdotl = dot(v, l) if view_dir is None else dot_with(l, view_dir)
        ldotr = reflect_dot(ndotl, ndotv, vdotl, twice_ndotv)
        out.append(LightGeometry(c, ndotl, ldotr, sat(ndotl), log_lobe_base(ldotr)))
    return out


def ambient_term(n, ambient) -> np.ndarray:
    """a(n): the ambient cube in the normal direction (N,3); times k_d by the caller."""
    return ambient_cube(n, ambient)


def rim_exponent(material) -> float:
    """k_rim = max(rim_exponent, 1) (Source clamps it)."""
    return max(float(material.rim_exponent), 1.0)


# ---------------------------------------------------------------- engine terms

def diffuse_engine(geometry, warp=None) -> np.ndarray:
    """sum_i c_i w_i, w_i = 2 ramp(h_i) with a warp ramp (ramp value 0.5 -> x1), else h_i^2;
    h_i = sat(0.5 n.l_i + 0.5). (N,3), not yet times k_d. `geometry`: list of LightGeometry;
    warp: a ramp table (sampled as a 1-D texture) or ColourStops (exact), see ramps.py."""
    total = None
    warp2 = None if warp is None else scaled(warp, 2.0)       # 2 ramp(h) = ramp2(h) exactly (x2 is exact)
    for g in geometry:
        h = half_lambert(g.ndotl)
        w = ramp_lookup(warp2, h, "linear") if warp is not None else (h * h)[:, None]
        if total is None:
            total = g.c * w
        else:
            total += g.c * w
    return total


def _masked_lobe_sum(geometry, exponent):
    """sum_i c_i sat(n.l_i) sat(l_i.r_v)^exponent, (N,3)."""
    total = None
    for g in geometry:
        if g.log_base is None:
            weight = sat(g.ndotl) * lobe(g.ldotr, exponent)
        else:
            weight = lobe_from_log(g.log_base, exponent)
            weight *= g.lit
        term = g.c * weight[:, None]
        if total is None:
            total = term
        else:
            total += term
    return total


def specular_engine(geometry, ndotv, k_s, k_spec, ranges=(0.0, 0.5, 1.0), phong_boost=1.0) -> np.ndarray:
    """S = (sum_i c_i sat(n.l_i) sat(l_i.r_v)^k_spec) k_s f_s phong_boost, f_s = fresnel_ranges(n.v). (N,3)"""
    scale = k_s * fresnel_ranges(ndotv, ranges)
    if not (np.ndim(phong_boost) == 0 and phong_boost == 1.0):
        scale *= phong_boost
    total = _masked_lobe_sum(geometry, k_spec)
    total *= scale[:, None]
    return total


def rim_engine(geometry, ndotv, k_r, k_rim, f_r=None) -> np.ndarray:
    """R = (sum_i c_i sat(n.l_i) sat(l_i.r_v)^k_rim) k_r f_r, f_r = sat(1 - n.v)^4 (pass f_r if known). (N,3)"""
    f_r = rim_fresnel(ndotv) if f_r is None else f_r
    total = _masked_lobe_sum(geometry, k_rim)
    total *= (k_r * f_r)[:, None]
    return total


def dedicated_rim(n, v, up, ambient, k_r, rim_boost=1.0, ndotv=None, f_r=None, view_dir=None) -> np.ndarray:
    """Engine dedicated rim: a(v) rim_boost sat(f_r k_r (n.u)). (N,3); ndotv, f_r, view_dir (the v
    every sample shares): if already known."""
    if f_r is None:
        f_r = rim_fresnel(dot(n, v) if ndotv is None else ndotv)
    weight = sat(f_r * k_r * _along(n, up))
    if rim_boost != 1.0:
        weight *= rim_boost
    return _view_ambient(v, ambient, weight, view_dir)


def _along(n, axis) -> np.ndarray:
    """n.axis per row; for a coordinate axis (the usual up) just that column (exact, no products)."""
    nonzero = np.flatnonzero(axis)
    if len(nonzero) == 1 and abs(float(axis[nonzero[0]])) == 1.0:
        column = n[:, int(nonzero[0])]
        return column if axis[nonzero[0]] > 0 else -column
    return dot_with(n, axis)


# ---------------------------------------------------------------- paper terms

def diffuse_paper(geometry, warp=None, alpha=0.5, beta=0.5, gamma=1.0) -> np.ndarray:
    """sum_i c_i w(sat(alpha n.l_i + beta)^gamma); w = warp ramp lookup, identity without one. (N,3)"""
    total = None
    for g in geometry:
        h = half_lambert(g.ndotl, alpha, beta)
        if gamma != 1.0:
            h = h ** gamma
        w = ramp_lookup(warp, h, "linear") if warp is not None else h[:, None]
        total = g.c * w if total is None else total + g.c * w
    return total


def specular_paper(vdotr, f_s, k_spec, phong_boost=1.0) -> np.ndarray:
    """One light's spec lobe: f_s phong_boost sat(v.r_i)^k_spec (k_s is applied outside the max). (N,)"""
    return f_s * phong_boost * lobe(vdotr, k_spec)


def rim_paper(vdotr, f_r, k_r, k_rim) -> np.ndarray:
    """One light's rim lobe: f_r k_r sat(v.r_i)^k_rim (k_s is applied outside the max). (N,)"""
    return f_r * k_r * lobe(vdotr, k_rim)


def dedicated_rim_paper(n, v, up, ambient, k_r, rim_boost=1.0, ndotv=None, view_dir=None) -> np.ndarray:
    """Paper dedicated rim: sat(n.u) f_r k_r a(v) (times rim_boost, 1 in the paper). (N,3)"""
    weight = rim_boost * sat(_along(n, up)) * rim_fresnel(dot(n, v) if ndotv is None else ndotv) * k_r
    return _view_ambient(v, ambient, weight, view_dir)


def _view_ambient(v, ambient, weight, view_dir=None) -> np.ndarray:
    """a(v) weight, (N,3) column-major. An orthographic camera has one v for every sample (view_dir,
    or found by a check of N rows, a tenth of the lookup's cost): then the cube is read once."""
    if view_dir is not None or (len(v) > 1 and bool(np.all(v == v[:1]))):
        row = ambient_cube(v[:1] if view_dir is None else np.asarray(view_dir, v.dtype)[None, :], ambient)[0]
        out = np.empty(v.shape, dtype=np.result_type(weight, row), order="F")
        for ch in range(3):
            np.multiply(weight, row[ch], out=out[:, ch])
        return out
    return ambient_cube(v, ambient) * weight[:, None]


# ---------------------------------------------------------------- composition

def _prepare(surface, lights, ambient, up, material, terms):
    terms = frozenset(terms)
    unknown = terms - set(TERMS)
    if unknown:
        raise ValueError(f"tf2 terms {sorted(unknown)}: expected a subset of {TERMS}")
    validate_material(material)
    dtype = float_dtype(surface.n)
    n = surface_normal(surface, dtype)
    v = np.asarray(surface.v, dtype)
    amb = np.asarray(getattr(ambient, "colours", ambient), dtype)
    u = normalize(np.asarray(up, dtype)[None, :])[0]
    ls = [(np.asarray(s.l, dtype), np.asarray(s.c, dtype), _shared(getattr(s, "direction", None), dtype))
          for s in lights]
    warp = material.warp                  # a table (ramp_lookup reads it in the shading dtype) or ColourStops
    return terms, dtype, n, v, amb, u, ls, warp, _shared(getattr(surface, "view_dir", None), dtype)


def _shared(direction, dtype):
    """A (3,) direction every sample shares, in the shading dtype (None stays None)."""
    return None if direction is None else np.asarray(direction, dtype).reshape(3)


def shade(surface, lights, ambient, up, material, terms) -> np.ndarray:
    """(N,3) linear RGB for the covered samples; evaluates only the terms in `terms`."""
    terms, dtype, n, v, amb, u, ls, warp, view_dir = _prepare(surface, lights, ambient, up, material, terms)
    if len(n) == 0:
        return np.zeros((0, 3), dtype=dtype)
    k_d = np.asarray(surface.k_d, dtype)
    k_s = np.asarray(surface.k_s, dtype)
    k_spec = np.asarray(surface.k_spec, dtype)
    k_r = np.asarray(surface.k_r, dtype)
    tint = as_rgb(material.phong_tint, dtype, f"{material.name!r} phong_tint")
    if "specular" in terms:
        check_exponent(k_spec, f"material {material.name!r} surface k_spec")
    k_rim = rim_exponent(material)
    paper = material.variant == "paper"

    ndotv = dot(n, v) if view_dir is None else dot_with(n, view_dir)
    geometry = light_geometry(n, v, ls, ndotv, reflection=bool(terms & {"specular", "rim"}), view_dir=view_dir)
    acc = ambient_term(n, amb) if "ambient" in terms else None
    if "diffuse" in terms and geometry:
        if paper:
            alpha, beta, gamma = (float(x) for x in material.half_lambert)
            d = diffuse_paper(geometry, warp, alpha, beta, gamma)
        else:
            d = diffuse_engine(geometry, warp)
        if acc is None:
            acc = d
        else:
            acc += d
    if acc is None:
        diffuse = np.zeros(n.shape, dtype=dtype)
    else:
        acc *= k_d
        diffuse = acc

    if paper:
        view = _view_paper(n, v, u, amb, geometry, ndotv, k_s, k_spec, k_r, k_rim, material, terms, view_dir)
    else:
        view = _view_engine(n, v, u, amb, geometry, ndotv, k_s, k_spec, k_r, k_rim, material, terms, view_dir)
    if view is None:
        return diffuse
    if np.any(tint != 1):                 # white tint (the default): x 1 is exact, skip it
        view = view * tint
    view += diffuse
    return view


def _per_sample_or_float(x):
    """A PER_SAMPLE_PARAMS value: an (N,) array as it is, anything else as a float."""
    return x if isinstance(x, np.ndarray) else float(x)


def _view_engine(n, v, u, amb, geometry, ndotv, k_s, k_spec, k_r, k_rim, material, terms, view_dir=None):
    s = r = None
    if "specular" in terms and geometry:
        s = specular_engine(geometry, ndotv, k_s, k_spec, tuple(material.fresnel_ranges),
                            _per_sample_or_float(material.phong_boost))
    f_r = rim_fresnel(ndotv) if ("rim" in terms and geometry) or "dedicated_rim" in terms else None
    if "rim" in terms and geometry:
        r = rim_engine(geometry, ndotv, k_r, k_rim, f_r)
    view = np.maximum(s, r) if (s is not None and r is not None) else (s if s is not None else r)
    if "dedicated_rim" in terms:
        dr = dedicated_rim(n, v, u, amb, k_r, float(material.rim_boost), ndotv, f_r, view_dir)
        if view is None:
            view = dr
        else:
            view += dr
    return view


def _view_paper(n, v, u, amb, geometry, ndotv, k_s, k_spec, k_r, k_rim, material, terms, view_dir=None):
    view = None
    want_s, want_r = "specular" in terms, "rim" in terms
    if (want_s or want_r) and geometry:
        f_s = fresnel_ranges(ndotv, tuple(material.fresnel_ranges)) if want_s else None
        f_r = rim_fresnel(ndotv) if want_r else None
        for g in geometry:
            s = specular_paper(g.ldotr, f_s, k_spec, _per_sample_or_float(material.phong_boost)) if want_s else None
            r = rim_paper(g.ldotr, f_r, k_r, k_rim) if want_r else None
            m = np.maximum(s, r) if (want_s and want_r) else (s if want_s else r)
            m *= k_s                                  # k_s max(f_s ..., f_r k_r ...): both lobes
            term = g.c * m[:, None]
            view = term if view is None else view + term
    if "dedicated_rim" in terms:
        dr = dedicated_rim_paper(n, v, u, amb, k_r, float(material.rim_boost), ndotv, view_dir)
        view = dr if view is None else view + dr
    return view
