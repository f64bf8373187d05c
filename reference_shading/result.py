"""What a render hands over: the image, the G-buffer AOVs asked for, the plan it ran, its timings."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

# AOV names and what they hold (H,W[,C]); every AOV is defined on covered pixels, background = 0 / -1.
AOV_NAMES = {
    "coverage": "float32 (H,W) fraction of samples that hit geometry (alpha)",
    "mask": "bool (H,W) coverage >= 0.5",
    "depth": "float32 (H,W) distance along the camera axis",
    "position": "float32 (H,W,3) world position",
    "geometric_normal": "float32 (H,W,3) face normal facing the eye",
    "normal": "float32 (H,W,3) interpolated shading normal",
    "uv": "float32 (H,W,2) texture coordinates",
    "face_id": "int32 (H,W) triangle index, -1 background",
    "part": "int32 (H,W) index into Render.part_names, -1 background",
    "material": "int32 (H,W) index into Scene.materials, -1 background",
    "albedo": "float32 (H,W,3) k_d, linear RGB",
    "ndotl": "float32 (H,W,L) n.l per light, unclamped, in [-1,1]",
    "ndotv": "float32 (H,W) n.v",
    "shadow": "float32 (H,W,L) light visibility per light (1 lit, 0 shadowed)",
}


@dataclass
class Render:
    linear: np.ndarray | None          # (H,W,3) float32 linear RGB, straight (not premultiplied), HDR kept
    coverage: np.ndarray               # (H,W) float32 alpha
    aovs: dict[str, np.ndarray]
    part_names: list[str]
    plan: "object"                     # reference_shading.plan.Plan that was run
    timings: dict[str, float] = field(default_factory=dict)   # seconds per stage

    @property
    def mask(self) -> np.ndarray:
        return self.coverage >= 0.5

    @property
    def srgb(self) -> np.ndarray:
        """(H,W,4) uint8 sRGB-encoded colour, alpha from coverage."""
        from .colour import linear_to_srgb8
        rgb = np.zeros(self.coverage.shape + (3,), np.float32) if self.linear is None else self.linear
        alpha = np.round(np.clip(self.coverage, 0, 1) * 255).astype(np.uint8)
        return np.dstack([linear_to_srgb8(rgb), alpha])
