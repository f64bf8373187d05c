"""The integrator: camera rays -> visibility -> G-buffer -> per-material shading -> resolved pixels.

Shading happens per covered *sample* (stratified supersampling, reference_shading.camera), in linear
light; pixels are the mean of their covered samples (straight colour) with coverage as alpha.
Continuous AOVs are averaged over a pixel's covered samples; discrete ones (face_id, part, material)
come from its first covered sample in stratum order, so they are exact labels, never blends.

Shadows: cast shadows come from shadow rays, attached shadows from the shading model. A shadow ray
is cast only where the geometric normal faces the light (ng·l > 0); elsewhere the surface faces away
and the model's own falloff (Lambert clamp, half-Lambert wrap) decides, as in the engine, where
characters are not self-shadowed by their own back faces.
"""
from __future__ import annotations

import time

import numpy as np

from .camera import look_at_basis, primary_rays
from .plan import Needs, Plan, make_plan
from .result import Render
from .scene import Light, Material, Scene
from .shading import get_model
from .shading.common import LightSample, Surface, dot, normalize
from .shading.ramps import sample_texture
from .visibility import Visibility

_DISCRETE = {"face_id", "part", "material"}          # G-buffer names = AOV names
_CONTINUOUS_GB = {"depth", "position", "geometric_normal", "normal", "uv"}


class _Clock:
    def __init__(self):
        self.timings: dict[str, float] = {}
        self._t = time.perf_counter()

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.timings[stage] = self.timings.get(stage, 0.0) + (now - self._t)
        self._t = now


def render(scene: Scene, needs: Needs = Needs(), *, visibility: Visibility | None = None,
           threads: int | None = None) -> Render:
    """Render `scene`, running only what `needs` and the scene's materials and lights call for.

    Pass a `visibility` built once for scene.geometry to reuse its committed Embree scene across
    views. Returns a Render with linear RGB (None when needs.shading is False), coverage, the AOVs
    asked for, the Plan that ran and per-stage timings in seconds.
    """
    clock = _Clock()
    validate_scene(scene)
    plan = make_plan(scene, needs)
    vis = visibility or Visibility(scene.geometry, threads=threads)
    clock.lap("setup")

    cam = scene.camera
    h, w, spp = cam.height, cam.width, max(1, cam.spp)
    origins, dirs = primary_rays(cam, dtype=np.float64)   # float64: Visibility re-centres far meshes before float32
    clock.lap("rays")

    want = {"hit"} | _gbuffer_wants(needs)
    gb = vis.gbuffer(origins, dirs, want=want)
    hit = gb["hit"]
    idx = np.flatnonzero(hit)
    pix = idx // spp
    hits_per_pixel = np.bincount(pix, minlength=h * w)
    coverage = (hits_per_pixel / spp).astype(np.float32)
    clock.lap("visibility")

    aovs: dict[str, np.ndarray] = {"coverage": coverage.reshape(h, w)}
    linear = None
    samples = {}
    if needs.shading or {"albedo", "ndotl", "ndotv", "shadow"} & set(needs.aovs):
        samples = _shade_samples(scene, plan, vis, gb, idx, dirs, needs, clock)
    if needs.shading:
        linear = _resolve(samples["rgb"], pix, hits_per_pixel, h, w)
    for name in needs.aovs:
        if name in ("coverage",):
            continue
        if name == "mask":
            aovs["mask"] = aovs["coverage"] >= 0.5
        elif name in _DISCRETE:
            aovs[name] = _first_sample(gb[name][idx], pix, h, w)
        elif name in _CONTINUOUS_GB:
            value = _view_depth(cam, gb["position"][idx]) if name == "depth" else gb[name][idx]
            aovs[name] = _resolve(value, pix, hits_per_pixel, h, w)
        elif name in samples:
            aovs[name] = _resolve(samples[name], pix, hits_per_pixel, h, w)
    clock.lap("resolve")
    return Render(linear=linear, coverage=aovs["coverage"], aovs=aovs, part_names=list(scene.geometry.part_names),
                  plan=plan, timings=clock.timings)


def validate_scene(scene: Scene) -> None:
    cam = scene.camera
    if cam.width < 1 or cam.height < 1:
        raise ValueError(f"scene {scene.name}: camera: image size must be at least 1x1, found {cam.width}x{cam.height}")
    if cam.spp < 1:
        raise ValueError(f"scene {scene.name}: camera.spp: expected >= 1, found {cam.spp}")
    if len(scene.materials) < len(scene.geometry.material_names or [0]):
        raise ValueError(f"scene {scene.name}: materials: {len(scene.geometry.material_names)} material slots in "
                         f"the mesh but {len(scene.materials)} materials")
    for m in scene.materials:
        if not m.exponent > 0 or not m.rim_exponent > 0:
            raise ValueError(f"scene {scene.name}: material {m.name}: exponent and rim_exponent must be > 0")


def _gbuffer_wants(needs: Needs) -> set[str]:
    want = {"position"}  # depth AOV and shading both need it; cheap relative to the ray cast
    aovs = set(needs.aovs)
    if needs.shading or aovs & {"albedo", "ndotl", "ndotv", "shadow"}:
        want |= {"geometric_normal", "normal", "uv", "material"}
    want |= aovs & (_CONTINUOUS_GB - {"depth"})
    want |= aovs & _DISCRETE
    return want


def _view_depth(cam, p):
    forward, _, _ = look_at_basis(cam)
    return dot(p - np.asarray(cam.position), np.asarray(forward, dtype=p.dtype)[None, :])


def _shade_samples(scene: Scene, plan: Plan, vis: Visibility, gb: dict, idx, dirs, needs: Needs, clock) -> dict:
    """Per covered sample: rgb (when shading) and the light-dependent AOVs asked for."""
    n_s = len(idx)
    p = gb["position"][idx].astype(np.float64)
    ng = gb["geometric_normal"][idx].astype(np.float64)
    n = normalize(gb["normal"][idx].astype(np.float64), fallback=ng)
    uv = gb["uv"][idx].astype(np.float64)
    mat_id = gb["material"][idx]
    cam = scene.camera
    if cam.projection == "orthographic":
        v = np.broadcast_to(-np.asarray(dirs[idx[:1]] if n_s else [[0, 0, 1]], np.float64)[0], (n_s, 3)).copy()
    else:
        v = normalize(np.asarray(cam.position, np.float64)[None, :] - p)
    depth = _view_depth(cam, p)

    k_d, k_s, k_spec, k_r = _material_inputs(scene.materials, mat_id, uv)
    lights = []
    for i, light in enumerate(scene.lights):
        l, c = _light_at(light, p)
        if i in plan.shadow_lights and n_s:
            lights.append((l, c, _visibility(vis, p, ng, l, light, clock)))
        else:
            lights.append((l, c, None))
    out: dict[str, np.ndarray] = {}
    if "albedo" in needs.aovs:
        out["albedo"] = k_d
    if "ndotl" in needs.aovs:
        out["ndotl"] = np.stack([dot(n, l) for l, _, _ in lights], axis=-1) if lights else np.zeros((n_s, 0))
    if "ndotv" in needs.aovs:
        out["ndotv"] = dot(n, v)
    if "shadow" in needs.aovs:
        out["shadow"] = (np.stack([np.ones(n_s) if s is None else s for _, _, s in lights], axis=-1)
                         if lights else np.zeros((n_s, 0)))
    clock.lap("shadows")
    if not needs.shading:
        return out

    # Shading runs in float32: every input is a unit vector, a colour or a mask (positions, light
    # directions and shadow rays were settled in float64 above), and float32 halves its time.
    rgb = np.zeros((n_s, 3))
    up = np.asarray(scene.up, np.float64)
    ambient = np.asarray(scene.ambient.colours, np.float64)
    f32 = np.float32
    for m_index in np.unique(mat_id):
        material = scene.materials[m_index]
        sel = np.flatnonzero(mat_id == m_index)
        surface = Surface(n=n[sel].astype(f32), ng=ng[sel].astype(f32), v=v[sel].astype(f32), p=p[sel].astype(f32),
                          uv=uv[sel].astype(f32), depth=depth[sel].astype(f32), k_d=k_d[sel].astype(f32),
                          k_s=k_s[sel].astype(f32), k_spec=k_spec[sel].astype(f32), k_r=k_r[sel].astype(f32))
        samples = [LightSample(l=l[sel].astype(f32), c=(c[sel] * (1.0 if s is None else s[sel, None])).astype(f32))
                   for l, c, s in lights]
        terms = frozenset(plan.terms.get(material.name, ()))
        rgb[sel] = get_model(material.model).shade(surface, samples, ambient, up, material, terms)
    out["rgb"] = rgb
    clock.lap("shade")
    return out


def _material_inputs(materials: list[Material], mat_id, uv):
    """k_d, k_s, k_spec, k_r per sample, from constants or textures (SHADING.md §2 for the exponent map)."""
    n_s = len(mat_id)
    k_d = np.zeros((n_s, 3))
    k_s = np.zeros(n_s)
    k_spec = np.ones(n_s)
    k_r = np.zeros(n_s)
    for m_index in np.unique(mat_id):
        m = materials[m_index]
        sel = np.flatnonzero(mat_id == m_index)
        tuv = uv[sel]
        if m.albedo_texture is not None:
            tex = _texels(m.albedo_texture, tuv)
            k_d[sel] = tex[:, :3] if tex.shape[1] >= 3 else tex[:, :1]   # grey (+alpha): the grey as RGB
        else:
            k_d[sel] = np.asarray(m.albedo, float)[None, :]
        k_s[sel] = (_texels(m.specular_mask_texture, tuv)[:, 0] if m.specular_mask_texture is not None
                    else m.specular_mask)
        rim = np.full(len(sel), m.rim_mask)
        if m.exponent_texture is not None:
            tex = _texels(m.exponent_texture, tuv)
            k_spec[sel] = 1.0 + 149.0 * tex[:, 0]           # exponent = 1 + 149 R (range 1..150)
            if tex.shape[1] in (2, 4):                      # k_r = lerp(1, A, rim_mask_amount)
                rim = rim * (1.0 + m.rim_mask_amount * (tex[:, -1] - 1.0))
        else:
            k_spec[sel] = m.exponent
        k_r[sel] = rim
    return k_d, k_s, k_spec, k_r


def _texels(tex, uv) -> np.ndarray:
    """sample_texture as (N, C) rows for any texture of shape (H,W) or (H,W,C), C = 1..4."""
    out = sample_texture(tex, uv)
    return out[:, None] if out.ndim == 1 else out


def _light_at(light: Light, p):
    """Unit direction to the light and c = colour x intensity x attenuation, per sample."""
    colour = np.asarray(light.colour, float) * light.intensity
    if light.kind == "directional":
        l = np.broadcast_to(normalize(np.asarray(light.direction, float)[None, :]), p.shape).copy()
        return l, np.broadcast_to(colour, p.shape).copy()
    to_light = np.asarray(light.position, float)[None, :] - p
    d = np.sqrt(dot(to_light, to_light))
    a0, a1, a2 = light.attenuation
    att = 1.0 / np.maximum(a0 + a1 * d + a2 * d * d, 1e-12)    # 1 / (a0 + a1 d + a2 d²)
    l = normalize(to_light)   # a light exactly at the surface point: l = 0, so n·l = 0 (finite, unlit)
    return l, colour[None, :] * att[:, None]


def _visibility(vis: Visibility, p, ng, l, light: Light, clock) -> np.ndarray:
    """1 where the light is visible, 0 where something lies between; only where ng faces the light."""
    s = np.ones(len(p))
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


def _resolve(values, pix, hits_per_pixel, h, w):
    """Mean over each pixel's covered samples (0 where none), shaped (h, w[, c]), float32."""
    values = np.asarray(values, np.float64)
    denom = np.maximum(hits_per_pixel, 1)
    if values.ndim == 1:
        out = np.bincount(pix, weights=values, minlength=h * w) / denom
        return out.reshape(h, w).astype(np.float32)
    c = values.shape[1]
    out = np.stack([np.bincount(pix, weights=values[:, k], minlength=h * w) / denom for k in range(c)], axis=-1)
    return out.reshape(h, w, c).astype(np.float32)


def _first_sample(values, pix, h, w):
    out = np.full(h * w, -1, np.int32)
    uniq, first = np.unique(pix, return_index=True)
    out[uniq] = values[first]
    return out.reshape(h, w)
