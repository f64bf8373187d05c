"""Directional ambient: the ambient cube a(x) (SHADING.md section 3; Source SDK vertexlitgeneric)."""
from __future__ import annotations

import numpy as np

FACE_ORDER = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")


def ambient_cube(x, colours) -> np.ndarray:
    """a(x) = x_x^2 C[±X] + x_y^2 C[±Y] + x_z^2 C[±Z], the face chosen by the sign of each component.

    x: (N,3) unit directions (a zero row gives 0; non-unit rows are not renormalised here).
    colours: (6,3) linear RGB in the order +X, -X, +Y, -Y, +Z, -Z (a component of exactly 0 picks the
    + face, with weight 0). For unit x the three weights sum to 1, so a uniform cube returns its colour.
    Returns (N,3) linear RGB in the dtype of x (float64 for non-float x).
    """
    x = np.asarray(x)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"ambient_cube x: expected an (N,3) array of directions, got shape {x.shape}")
    dtype = x.dtype if x.dtype in (np.float32, np.float64) else np.dtype(np.float64)
    c = np.asarray(getattr(colours, "colours", colours), dtype=dtype)
    if c.shape != (6, 3):
        raise ValueError(f"ambient cube colours: expected shape (6,3) in order {FACE_ORDER}, got {c.shape}")
    x = x.astype(dtype, copy=False)
    # channel by channel over contiguous 1-D columns (the result is column-major). The weight
    # x_axis^2 is split into its + and - face parts (one of them exactly 0), which selects the face
    # without a per-element branch: w+ C[+axis] + w- C[-axis] = x_axis^2 C[face] exactly.
    out = np.zeros(x.shape, dtype=dtype, order="F")
    parts = []
    for axis in range(3):
        comp = x[:, axis]
        w = comp * comp
        w_plus = w * (comp >= 0)
        parts.append((w_plus, w - w_plus, c[2 * axis], c[2 * axis + 1]))
    for ch in range(3):
        acc = out[:, ch]
        for w_plus, w_minus, c_plus, c_minus in parts:
            acc += w_plus * c_plus[ch]
            acc += w_minus * c_minus[ch]
    return out
