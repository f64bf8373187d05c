"""The lineup: per team, every class side by side at gameplay size, as a player sees them.

`lineup_image(renders, classes, team, view, height_px, background=None)` composites one strip: each
class's render (RGBA, sRGB, straight alpha = coverage) shrunk to `height_px` tall by area averaging
(PIL's BOX filter: each output pixel the mean of the pixels it covers, as a GPU's mip level), placed
left to right with a gap, over `background` — an (H,W,3|4) uint8 image stretched to the strip
(environment screenshots, issue 20) — or the neutral grey when None. Compositing is the "over"
operator on the sRGB values with the coverage as alpha (what a game's UI blend does).
"""
from __future__ import annotations

import numpy as np
from PIL import Image

from readkit.report import plots

NEUTRAL = (128, 128, 128)       # the neutral background: sRGB mid grey
GAP_PX = 4                      # between two characters, at gameplay size
DEFAULT_HEIGHT_PX = 48          # gameplay height when the roster names no thumbnail_px
SHOW_SCALE = 2                  # shown at 2 CSS px per pixel, pixelated (each game pixel visible)


def _shrink(rgba: np.ndarray, height_px: int) -> np.ndarray:
    """The render cropped to its coverage box and area-averaged to `height_px` tall (premultiplied,
    so the colour of half-covered pixels is not darkened by the transparent black around them)."""
    a = np.asarray(rgba)
    alpha = a[..., 3] if a.shape[-1] == 4 else np.full(a.shape[:2], 255, np.uint8)
    rows, cols = np.flatnonzero(alpha.any(axis=1)), np.flatnonzero(alpha.any(axis=0))
    if rows.size == 0:
        return np.zeros((height_px, 1, 4), np.uint8)
    a = a[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
    alpha = alpha[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
    h, w = alpha.shape
    width = max(1, round(w * height_px / h))
    pre = np.dstack([a[..., :3] * (alpha[..., None] / 255.0), alpha]).astype(np.float32)
    out = np.dstack([np.asarray(Image.fromarray(np.ascontiguousarray(pre[..., k])).resize((width, height_px), Image.BOX))
                     for k in range(4)])
    cov = out[..., 3:4] / 255.0
    rgb = np.divide(out[..., :3], cov, out=np.zeros_like(out[..., :3]), where=cov > 1e-6)
    return np.dstack([np.clip(np.round(rgb), 0, 255), np.clip(np.round(out[..., 3]), 0, 255)]).astype(np.uint8)


def _background(background, h: int, w: int) -> np.ndarray:
    if background is None:
        return np.broadcast_to(np.asarray(NEUTRAL, np.float32), (h, w, 3)).copy()
    b = np.asarray(background)
    img = Image.fromarray(b[..., :3] if b.ndim == 3 else b).convert("RGB").resize((w, h), Image.BOX)
    return np.asarray(img, np.float32)


def lineup_image(renders: dict, classes, team: str, view: str, height_px: int, background=None) -> np.ndarray | None:
    """(H,W,3) uint8 strip of `classes` of `team` in `view` at `height_px` over `background`
    (module docstring); None when none of them was rendered."""
    shrunk = [_shrink(renders[(c, team, view)], height_px) for c in classes if (c, team, view) in renders]
    if not shrunk:
        return None
    w = sum(s.shape[1] for s in shrunk) + GAP_PX * (len(shrunk) + 1)
    h = height_px + 2 * GAP_PX
    out = _background(background, h, w)
    x = GAP_PX
    for s in shrunk:
        cov = s[..., 3:4].astype(np.float32) / 255.0
        region = out[GAP_PX:GAP_PX + height_px, x:x + s.shape[1]]
        region[:] = s[..., :3] * cov + region * (1.0 - cov)
        x += s.shape[1] + GAP_PX
    return np.clip(np.round(out), 0, 255).astype(np.uint8)


def lineup_models(renders: dict, classes, height_px=None, view: str | None = None, background=None,
                  on: str = "") -> list[dict]:
    """Per team, the lineup strip as a picture for the template: {team, uri, w, h, alt, view, on}; `on`
    names the background (an environment; "" for the neutral grey, drawn as exact pixels in lossless
    WebP — over a screenshot the strip is a photograph and goes as lossy WebP)."""
    if not renders:
        return []
    height_px = int(height_px or DEFAULT_HEIGHT_PX)
    views = list(dict.fromkeys(k[2] for k in renders))
    view = view if view in views else ("front" if "front" in views else views[0])
    out = []
    for team in dict.fromkeys(k[1] for k in renders):
        img = lineup_image(renders, list(classes), team, view, height_px, background)
        if img is not None:
            where = f" in {on}" if on else ""
            uri = plots.lossless_webp_uri(img) if background is None else plots.webp_uri(img)
            out.append({"team": team, "view": view, "uri": uri, "w": img.shape[1] * SHOW_SCALE, "on": on,
                        "h": img.shape[0] * SHOW_SCALE, "alt": f"{team} lineup{where}, {view} view, {height_px} px tall"})
    return out


def lineups(renders: dict, classes, height_px=None, backgrounds: dict | None = None) -> list[dict]:
    """The neutral lineup, then the same lineup standing in each named background (environment)."""
    out = lineup_models(renders, classes, height_px)
    for name, img in (backgrounds or {}).items():
        out += lineup_models(renders, classes, height_px, background=img, on=name)
    return out


__all__ = ["NEUTRAL", "lineup_image", "lineup_models", "lineups"]
