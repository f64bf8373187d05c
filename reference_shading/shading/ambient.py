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
    # Channel by channel over contiguous 1-D columns (the result is column-major). Per axis the
    # weight w = x_axis^2 splits into its + and - face parts, w+ = w [x_axis >= 0] and w- = w - w+
    # (one of them exactly 0), which selects the face without a per-element branch:
    # w+ C[+axis] + w- C[-axis] = x_axis^2 C[face] exactly. Only what the cube calls for is computed:
    # an axis whose two faces are equal reads w C, a zero colour adds nothing, and when every axis
    # reads one colour, a channel in which the three are equal (C) is (w_x + w_y + w_z) C.
    out = np.zeros(x.shape, dtype=dtype, order="F")
    cl = c.tolist()                       # Python floats (exactly the dtype's values): cheap tests
    weights = []                          # per axis: [(weight, face index)], one or two entries
    for axis in range(3):
        comp = x[:, axis]
        w = comp * comp
        if cl[2 * axis] != cl[2 * axis + 1]:
            w_plus = w * (comp >= 0)
            weights.append([(w_plus, 2 * axis), (w - w_plus, 2 * axis + 1)])
        else:
            weights.append([(w, 2 * axis)])
    total = None
    for ch in range(3):
        acc = out[:, ch]
        if all(len(ws) == 1 for ws in weights) and cl[0][ch] == cl[2][ch] == cl[4][ch]:
            if cl[0][ch] != 0:
                if total is None:
                    total = weights[0][0][0] + weights[1][0][0]
                    total += weights[2][0][0]
                np.multiply(total, cl[0][ch], out=acc)
            continue
        for ws in weights:
            for weight, face in ws:
                if cl[face][ch] != 0:
                    acc += weight * cl[face][ch]
    return out
