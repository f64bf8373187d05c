"""Lights at the shading points: direction to the light, colour x attenuation, shadow-ray visibility.

Shadows: cast shadows come from shadow rays, attached shadows from the shading model. A shadow ray
is cast only where the geometric normal faces the light (ng·l > 0); elsewhere the surface faces away
and the model's own falloff (Lambert clamp, half-Lambert wrap) decides, as in the engine, where
characters are not self-shadowed by their own back faces.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .scene import Light
from .shading.common import LightSample, dot, empty_columns, normalize
from .visibility import Visibility


class LightAt(NamedTuple):
    """One light at M shading points."""

    l: np.ndarray                  # (M,3) unit direction to the light (float32 directional, float64 point)
    c: np.ndarray                  # (M,3) colour x intensity x attenuation
    shadow: np.ndarray | None      # (M,) float32 1 lit, 0 shadowed; None where no shadow rays are cast
    direction: np.ndarray | None   # (3,) the l every point shares (a directional light), else None


def lights_at(lights: list[Light], shadow_lights, vis: Visibility, p, ng) -> list[LightAt]:
    """Every light at the points p (M,3) float64 with geometric normals ng (M,3), facing the eye;
    shadow rays (through vis) for the lights whose indices are in shadow_lights."""
    out = []
    for i, light in enumerate(lights):
        l, c = _light_at(light, p)
        s = _visibility(vis, p, ng, l, light) if (i in shadow_lights and len(p)) else None
        out.append(LightAt(l, c, s, l[0].copy() if light.kind == "directional" and len(p) else None))
    return out


def light_samples(lights: list[LightAt], pick) -> list[LightSample]:
    """What the shading models receive of each light for the points pick(x) selects of every (M,...)
    array x: l in float32, c x shadow visibility as float32 columns."""
    return [LightSample(l=pick(light.l).astype(np.float32, copy=False),
                        c=_light_colour(pick(light.c), None if light.shadow is None else pick(light.shadow)),
                        direction=light.direction)
            for light in lights]


def _light_colour(c, visible) -> np.ndarray:
    """c x shadow visibility (1 lit, 0 shadowed; None = no shadow rays) as float32 columns."""
    out = empty_columns(len(c), 3)
    for ch in range(3):
        out[:, ch] = c[:, ch] if visible is None else c[:, ch] * visible
    return out


def _light_at(light: Light, p):
    """Unit direction to the light and c = colour x intensity x attenuation, per sample (M,3):
    float32 for a directional light, float64 for a point light (computed from float64 positions)."""
    colour = np.asarray(light.colour, float) * light.intensity
    if light.kind == "directional":       # the same for every sample: float32 straight away
        l = empty_columns(len(p), 3)
        l[:] = normalize(np.asarray(light.direction, float)[None, :])[0]
        c = empty_columns(len(p), 3)
        c[:] = colour
        return l, c
    to_light = np.asarray(light.position, float)[None, :] - p
    d = np.sqrt(dot(to_light, to_light))
    a0, a1, a2 = light.attenuation
    att = 1.0 / np.maximum(a0 + a1 * d + a2 * d * d, 1e-12)    # 1 / (a0 + a1 d + a2 d²)
    l = normalize(to_light)   # a light exactly at the surface point: l = 0, so n·l = 0 (finite, unlit)
    return l, colour[None, :] * att[:, None]


def _visibility(vis: Visibility, p, ng, l, light: Light) -> np.ndarray:
    """1 where the light is visible, 0 where something lies between; only where ng faces the light."""
    s = np.ones(len(p), np.float32)
    facing = np.flatnonzero(dot(ng, l) > 0)
    if len(facing) == 0:
        return s
    o = vis.shadow_origins(p[facing], ng[facing])
    if light.kind == "directional":
        tmax = np.full(len(facing), np.inf, np.float32)
    else:
        tmax = (np.sqrt(dot(np.asarray(light.position)[None, :] - o, np.asarray(light.position)[None, :] - o))
                * (1 - 1e-4)).astype(np.float32)
    blocked = vis.occluded(o, l[facing].astype(np.float32), tmax)
    s[facing[blocked]] = 0.0
    return s
