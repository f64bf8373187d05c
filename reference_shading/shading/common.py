"""What every shading model receives: flat per-sample arrays over the covered samples only.

A shading model is a module with `NAME`, `TERMS` (the terms it can evaluate), `terms_needed(material,
lights) -> frozenset` (what the plan should run for this material) and `shade(surface, lights,
ambient, up, material, terms) -> (N,3)` linear RGB. `shade` evaluates exactly the terms in `terms`
and nothing else: a term left out contributes nothing and costs nothing.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Surface:
    """N covered samples. All vectors unit length, world space, float32 or float64."""

    n: np.ndarray        # (N,3) shading normal
    ng: np.ndarray       # (N,3) geometric normal, facing the eye
    v: np.ndarray        # (N,3) direction to the eye
    p: np.ndarray        # (N,3) position
    uv: np.ndarray       # (N,2)
    depth: np.ndarray    # (N,) distance along the view axis (z for X-Toon)
    k_d: np.ndarray      # (N,3) albedo, linear RGB
    k_s: np.ndarray      # (N,) specular mask
    k_spec: np.ndarray   # (N,) specular exponent (> 0)
    k_r: np.ndarray      # (N,) rim mask
    # n is unit length already (the renderer's G-buffer normalizes it, reference_shading.gbuffer):
    # the models use it as given instead of normalizing it again
    unit_normals: bool = False
    # (3,) the v every sample shares (an orthographic camera), else None: models may use it in place
    # of per-sample products with v (same values: v holds this row N times)
    view_dir: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.n)


@dataclass
class LightSample:
    """One light as seen from each sample."""

    l: np.ndarray        # (N,3) unit direction to the light
    c: np.ndarray        # (N,3) colour x intensity x attenuation x shadow visibility, linear RGB
    # (3,) the l every sample shares (a directional light), else None; as Surface.view_dir
    direction: np.ndarray | None = None


def sat(x):
    """sat(x) = clamp(x, 0, 1)."""
    return np.clip(x, 0.0, 1.0)


def dot(a, b):
    """Row-wise dot product of (N,3) arrays, elementwise (no BLAS)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def dot_with(a, vec):
    """Row-wise dot product of (N,3) rows with one (3,) vector; the same float operations, in the
    same order, as dot(a, rows of vec), reading only a."""
    x, y, z = (a.dtype.type(c) for c in vec)
    return a[..., 0] * x + a[..., 1] * y + a[..., 2] * z


def normalize(x, fallback=None):
    """Unit rows; zero-length rows become `fallback` rows (or stay zero)."""
    length = np.sqrt(dot(x, x))[..., None]
    ok = length > 1e-20
    out = np.where(ok, x / np.where(ok, length, 1.0), 0.0)
    if fallback is not None:
        out = np.where(ok, out, fallback)
    return out


def empty_columns(n: int, c: int) -> np.ndarray:
    """An empty (n, c) float32 column-major array: each channel contiguous, the layout the shading reads."""
    return np.empty((n, c), dtype=np.float32, order="F")


def gather_rows(table, idx) -> np.ndarray:
    """table[idx] for an (M,) or (M,C) table; (N,C) results come column-major (each channel
    contiguous), the layout in which elementwise numpy over channels runs at full speed (a
    row-major (N,3) array broadcast against (N,1) or (3,) runs an inner loop of length 3)."""
    t = np.asarray(table)
    if t.ndim == 1:
        return t.take(idx)
    return t.T.take(idx, axis=1).T
