"""X-Toon (Barla, Thollot, Markosian, NPAR 2006): a 2D toon texture T(x, D) (SHADING.md section 4).

    x = sat(sum_i Y(c_i) (0.5 (n.l_i) + 0.5))   (n.l mapped from [-1,1] to [0,1] for one white light)
    I = T(x, D)

The texture holds the final colours, so light colours enter only through their Rec. 709 luminance
Y(c_i) (which holds intensity, attenuation and shadow visibility): cast shadow, or no light, is the
darkest tone x = 0, never black.

Detail D in [0,1], chosen by params["detail"]:
- "depth" (default): D = 1 - log(z/z_min) / log(z_max/z_min), z_max = r z_min, clamped to [0,1];
  z = surface.depth; params "z_min" (default: the smallest positive depth among the samples
  shaded together) and "r" (> 1, default 4); z <= z_min gives D = 1.
- "orientation": D = |n.v|^r, params "r" (> 0, default 1): D falls to 0 at the silhouette.
- "highlight": D = |v.r_l|^s, r_l = 2 (n.l) n - l of the key (first) light, params "s" (> 0,
  default 8); D = 0 with no light.

The texture: params["texture"] an (H,W,3) linear-RGB array, columns along x, rows along D (row 0 is
D = 0), read with `texture2d_lookup` and used as the colour itself (k_d not applied). Without one,
the default texture is built from k_d:
    base(x) = k_d * lerp(shadow, 1, x),            shadow = params["shadow"], default (0.2, 0.25, 0.45)
    T(x, D) = D base(x) + (1 - D) bg(x)
where bg(x) = params["background"] (an (r,g,b) colour) if given, else Y(base(x)) (1,1,1), the grey of
equal Rec. 709 luminance: from dark cool to lit along x, desaturated toward the background at low D.
"""
from __future__ import annotations

import numpy as np

from .common import dot
from .lambert import prepare
from .ramps import texture2d_lookup
from .terms import as_rgb, check_exponent, lobe, luminance, reflect

NAME = "xtoon"
TERMS = ("diffuse",)
DETAILS = ("depth", "orientation", "highlight")
DEFAULT_SHADOW = (0.2, 0.25, 0.45)


def params(material) -> dict:
    """X-Toon params with defaults filled and checked; ValueError naming the material and key."""
    p = material.params
    name = material.name
    detail = p.get("detail", "depth")
    if detail not in DETAILS:
        raise ValueError(f"material {name!r} params.detail {detail!r}: expected one of {DETAILS}")
    try:
        r = float(p.get("r", 4.0 if detail == "depth" else 1.0))
        s = float(p.get("s", 8.0))
        z_min = None if p.get("z_min") is None else float(p["z_min"])
    except (TypeError, ValueError):
        raise ValueError(f"material {name!r} params: xtoon r, s, z_min must be numbers") from None
    if detail == "depth" and not (np.isfinite(r) and r > 1.0):
        raise ValueError(f"material {name!r} params.r: depth detail needs z_max/z_min = r > 1, got {r}")
    if detail == "orientation":
        check_exponent(r, f"material {name!r} params.r")
    if detail == "highlight":
        check_exponent(s, f"material {name!r} params.s")
    if z_min is not None and not (np.isfinite(z_min) and z_min > 0):
        raise ValueError(f"material {name!r} params.z_min: expected a number > 0, got {z_min}")
    texture = p.get("texture")
    if texture is not None:
        try:
            texture = np.asarray(texture, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"material {name!r} params.texture: expected an (H,W,3) array of numbers") from None
        if not np.isfinite(texture).all():
            raise ValueError(f"material {name!r} params.texture: expected finite values")
        if texture.ndim != 3 or texture.shape[2] != 3 or texture.shape[0] < 1 or texture.shape[1] < 1:
            raise ValueError(f"material {name!r} params.texture: expected an (H,W,3) array, got shape {texture.shape}")
    shadow = _param_colour(p.get("shadow", DEFAULT_SHADOW), f"{name!r} params.shadow")
    background = p.get("background")
    if background is not None:
        background = _param_colour(background, f"{name!r} params.background")
    return {"detail": detail, "r": r, "s": s, "z_min": z_min, "texture": texture,
            "shadow": shadow, "background": background}


def _param_colour(value, name: str) -> np.ndarray:
    """One (r,g,b) colour of finite numbers >= 0 (linear); ValueError naming `name` otherwise."""
    try:
        arr = as_rgb(value, np.float64, name)
    except (TypeError, ValueError):
        raise ValueError(f"material {name}: expected an (r,g,b) colour, got {value!r}") from None
    if arr.shape != (3,) or not np.isfinite(arr).all() or (arr < 0).any():
        raise ValueError(f"material {name}: expected an (r,g,b) colour of three finite numbers >= 0, got {value!r}")
    return arr


def validate_material(m) -> None:
    params(m)


def terms_needed(material, lights) -> frozenset:
    """Always the one term (unlit is the darkest tone, not black)."""
    return frozenset({"diffuse"})


def detail_depth(z, z_min, r) -> np.ndarray:
    """D = 1 - log(z/z_min)/log(r), clamped to [0,1]; z <= z_min (or non-finite) -> 1."""
    z = np.nan_to_num(np.asarray(z), nan=z_min, posinf=z_min * r, neginf=z_min)
    ratio = np.maximum(z / z_min, 1.0)
    return np.clip(1.0 - np.log(ratio) / np.log(r), 0.0, 1.0)


def detail_orientation(ndotv, r) -> np.ndarray:
    """D = |n.v|^r in [0,1]."""
    return lobe(np.abs(ndotv), r)


def detail_highlight(vdotr, s) -> np.ndarray:
    """D = |v.r_l|^s in [0,1]."""
    return lobe(np.abs(vdotr), s)


def default_toon(x, d, k_d, shadow=DEFAULT_SHADOW, background=None) -> np.ndarray:
    """The default T(x, D) built from k_d (see the module docstring), (N,3)."""
    x = x[:, None]
    d = d[:, None]
    sh = np.asarray(shadow, dtype=k_d.dtype)
    base = k_d * (sh + (1.0 - sh) * x)
    if background is None:
        bg = luminance(base)[:, None]
    else:
        bg = np.asarray(background, dtype=k_d.dtype)
    return d * base + (1.0 - d) * bg


def tone_index(n, lights) -> np.ndarray:
    """x = sat(sum_i Y(c_i) (0.5 n.l_i + 0.5)) in [0,1], (N,); 0 with no light."""
    x = np.zeros(len(n), dtype=n.dtype)
    for l, c in lights:
        x = x + luminance(c) * (0.5 * dot(n, l) + 0.5)
    return np.clip(x, 0.0, 1.0)


def detail(n, v, depth, lights, p) -> np.ndarray:
    """D in [0,1] for the detail mode in p["detail"] (module docstring), (N,)."""
    if p["detail"] == "depth":
        z = np.asarray(depth, dtype=n.dtype)
        z_min = p["z_min"]
        if z_min is None:
            pos = z[np.isfinite(z) & (z > 0)]
            z_min = float(pos.min()) if pos.size else 1.0
        return detail_depth(z, z_min, p["r"]).astype(n.dtype)
    if p["detail"] == "orientation":
        return detail_orientation(dot(n, v), p["r"])
    if not lights:
        return np.zeros(len(n), dtype=n.dtype)
    return detail_highlight(dot(v, reflect(lights[0][0], n)), p["s"])


def diffuse_xtoon(n, v, depth, lights, k_d, p) -> np.ndarray:
    """T(x, D), (N,3)."""
    x = tone_index(n, lights)
    d = detail(n, v, depth, lights, p)
    if p["texture"] is not None:
        return texture2d_lookup(p["texture"].astype(n.dtype), x, d)
    return default_toon(x, d, k_d, p["shadow"], p["background"])


def per_sample(material) -> bool:
    """False when the default z_min (the smallest depth among the samples shaded together) applies:
    then the renderer must shade the material's samples in one piece, not in cache-sized chunks."""
    p = params(material)
    return not (p["detail"] == "depth" and p["z_min"] is None)


def shade(surface, lights, ambient, up, material, terms) -> np.ndarray:
    """(N,3) linear RGB; only the terms in `terms`."""
    terms, dtype, n, amb, ls, k_d = prepare(surface, lights, ambient, terms, TERMS, NAME)
    if "diffuse" not in terms or len(n) == 0:
        return np.zeros(n.shape, dtype=dtype)
    p = params(material)
    return diffuse_xtoon(n, np.asarray(surface.v, dtype), surface.depth, ls, k_d, p)
