"""Scene description: geometry, materials, lights, ambient cube, camera.

Conventions (stated once, used everywhere):
- World space is right-handed, **+Y up** by default (glTF convention); `Scene.up` may say otherwise
  (Source is +Z up). Units are whatever the mesh uses; nothing here assumes metres.
- A character faces **+Z** in its own frame (glTF front); the "front" view looks at it from +Z.
- Colours are **linear RGB** floats. Colour textures are sRGB-decoded when loaded; data textures
  (masks, exponent maps, warp ramps given as images) are kept linear.
- Light direction `direction` is the unit vector *towards* the light (the l of SHADING.md).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

if TYPE_CHECKING:
    from .shading.ramps import ColourStops

Vec3 = tuple[float, float, float]

TF2_VARIANTS = ("engine", "paper")


@dataclass
class Geometry:
    """One triangle soup for the whole scene, with per-face labels.

    vertices (V,3) float64; faces (F,3) int; vertex_normals (V,3) (may contain zero-length rows for
    degenerate input; the shader falls back to the geometric normal); uv (V,2) or None;
    face_part (F,) index into part_names; face_material (F,) index into material_names, and
    Scene.materials[i] is the material of the faces with face_material == i (same order).
    """

    vertices: np.ndarray
    faces: np.ndarray
    vertex_normals: np.ndarray
    uv: np.ndarray | None
    face_part: np.ndarray
    part_names: list[str]
    face_material: np.ndarray
    material_names: list[str] = field(default_factory=list)   # names of face_material indices
    file_materials: dict = field(default_factory=dict)  # name -> {"albedo": (r,g,b) linear, "albedo_texture": array|None} from MTL/glTF

    @property
    def bounds(self) -> np.ndarray:
        """(2,3) axis-aligned min and max corner of the used vertices."""
        if len(self.faces):
            mask = np.zeros(len(self.vertices), bool)
            mask[np.asarray(self.faces).ravel()] = True
            used = self.vertices[mask]
        else:
            used = self.vertices
        return np.stack([used.min(axis=0), used.max(axis=0)])


@dataclass
class Material:
    """Everything a shading model may read. Unused fields are ignored by models that don't need them.

    Textures are float32 arrays (H,W,C) already decoded: colour textures in linear RGB, data textures
    linear in [0,1]. Textures override the constant beside them.
    """

    name: str = "default"
    model: str = "tf2"                       # a name in the reference_shading.shading registry
    variant: str = "engine"                  # tf2 only: "engine" (Source SDK skin shader) or "paper"
    albedo: Vec3 = (0.8, 0.8, 0.8)           # k_d, linear RGB
    albedo_texture: np.ndarray | None = None
    specular_mask: float = 1.0               # k_s
    specular_mask_texture: np.ndarray | None = None
    exponent: float = 25.0                   # k_spec (must be > 0)
    exponent_texture: np.ndarray | None = None   # R -> 1 + 149 R; A -> rim mask (engine)
    rim_mask: float = 1.0                    # k_r
    rim_mask_amount: float = 0.0             # engine: k_r = lerp(1, exponent_texture.A, amount)
    warp: np.ndarray | ColourStops | None = None   # ramp indexed by half-Lambert (None = h^2): an (M,3)
                                             # linear RGB table, sampled as a 1-D texture, or colour stops
    fresnel_ranges: Vec3 = (0.0, 0.5, 1.0)   # f_s (min, mid, max), both tf2 variants
    phong: bool = True
    phong_boost: float = 1.0
    phong_tint: Vec3 = (1.0, 1.0, 1.0)
    rim: bool = True
    rim_exponent: float = 4.0                # k_rim, clamped >= 1
    rim_boost: float = 1.0
    half_lambert: tuple[float, float, float] = (0.5, 0.5, 1.0)  # paper: alpha, beta, gamma
    params: dict = field(default_factory=dict)  # model-specific (gooch b,y,alpha,beta; lake ramp; xtoon ...)


@dataclass
class Light:
    kind: Literal["directional", "point"] = "directional"
    direction: Vec3 = (0.0, 0.0, 1.0)        # towards the light (directional)
    position: Vec3 = (0.0, 0.0, 0.0)         # point
    colour: Vec3 = (1.0, 1.0, 1.0)           # linear RGB
    intensity: float = 1.0
    attenuation: Vec3 = (1.0, 0.0, 0.0)      # a0, a1, a2: 1 / (a0 + a1 d + a2 d^2); point only
    shadows: bool = True
    name: str = ""


@dataclass
class AmbientCube:
    """Six linear RGB colours in the order +X, -X, +Y, -Y, +Z, -Z (SHADING.md section 3)."""

    colours: np.ndarray = field(default_factory=lambda: np.zeros((6, 3)))

    @classmethod
    def uniform(cls, rgb: Vec3) -> "AmbientCube":
        return cls(np.tile(np.asarray(rgb, float), (6, 1)))


VIEW_YAW = {"front": 0.0, "three_quarter": 45.0, "side": 90.0, "back": 180.0,
            "three_quarter_left": -45.0, "side_left": -90.0}


@dataclass
class Camera:
    projection: Literal["perspective", "orthographic"] = "perspective"
    position: Vec3 = (0.0, 0.0, 5.0)
    target: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov_y: float = 30.0                      # degrees, perspective
    ortho_height: float = 2.0                # world units spanned vertically, orthographic
    width: int = 256
    height: int = 256
    spp: int = 1                             # samples per pixel; a square number gives a full grid


@dataclass
class Scene:
    geometry: Geometry
    materials: list[Material]
    lights: list[Light]
    ambient: AmbientCube
    camera: Camera
    up: Vec3 = (0.0, 1.0, 0.0)
    name: str = "scene"
