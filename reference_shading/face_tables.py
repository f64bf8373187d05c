"""Per-face tables of a mesh's hit attributes, built lazily, in the ray caster's (Morton) face order.

For face (v0, v1, v2) and Embree's barycentrics (u, v), an attribute is a = a0 + u (a1 - a0) +
v (a2 - a0): each table holds a face's base a0 and its two edges. Two layouts: transposed tables
(k, F), one contiguous row per component (positions, in float64), and per-face records, each face's
float32 attributes and int32 labels in one 64-byte cache line, so that a hit reads one line where a
transposed table costs one line per component. Which attribute is read from which is
reference_shading.gbuffer's choice.
"""
from __future__ import annotations

import numpy as np

from .scene import Geometry

# per-face record columns of the float32 and int32 per-hit attributes, in record order:
# key -> (columns, source in FaceTables.columns, or None for an int32 label)
RECORD = {"normal": (9, "n"), "uv": (6, "uv"), "geometric_normal": (3, "ng"), "part": (1, None), "material": (1, None),
          "face_id": (1, None)}
_LINE = 16                # float32 values in a 64-byte cache line: records are whole lines, on line boundaries


def _unit_rows(a: np.ndarray) -> np.ndarray:
    """Rows of a scaled to unit length; zero, NaN or infinite rows become 0."""
    n = np.sqrt(a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1] + a[:, 2] * a[:, 2])
    ok = np.isfinite(n) & (n > 0)
    out = np.zeros_like(a)
    out[ok] = a[ok] / n[ok, None]
    return out


class FaceTables:
    """The per-face tables of `geometry` whose faces, in the order Embree sees them, are `faces`
    ((F,3) int32 indices into `vertices`, float64) and `face_of` (F,) int32 the geometry's index of
    each. Each table is built on first use and kept."""

    def __init__(self, geometry: Geometry, vertices: np.ndarray, faces: np.ndarray, face_of: np.ndarray):
        self.geometry = geometry
        self.vertices = vertices
        self.faces = faces
        self.face_of = face_of
        self._cache: dict = {}

    def columns(self, name: str) -> np.ndarray:
        """(F, k) float64 per-face columns of one attribute (no zero row)."""
        g, F, V = self.geometry, self.faces, self.vertices
        if name == "pos":        # v0, v1 - v0, v2 - v0
            v0, v1, v2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
            return np.hstack([v0, v1 - v0, v2 - v0])
        if name == "ng":         # unit face normal (v1 - v0) x (v2 - v0), zero if degenerate
            v0, v1, v2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
            return _unit_rows(np.cross(v1 - v0, v2 - v0))
        if name == "n":          # n0, n1 - n0, n2 - n0 (vertex normals; NaN/inf rows -> 0)
            N = np.asarray(g.vertex_normals, dtype=np.float64)
            if N.shape != V.shape:
                raise ValueError(f"geometry: vertex_normals must be {V.shape}, got {N.shape}")
            N = np.where(np.all(np.isfinite(N), axis=1, keepdims=True), N, 0.0)
            n0, n1, n2 = N[F[:, 0]], N[F[:, 1]], N[F[:, 2]]
            return np.hstack([n0, n1 - n0, n2 - n0])
        if name == "uv":         # uv0, uv1 - uv0, uv2 - uv0
            UV = np.asarray(g.uv, dtype=np.float64)
            if UV.shape != (len(V), 2):
                raise ValueError(f"geometry: uv must be ({len(V)},2), got {UV.shape}")
            UV = np.where(np.isfinite(UV), UV, 0.0)
            a, b, c = UV[F[:, 0]], UV[F[:, 1]], UV[F[:, 2]]
            return np.hstack([a, b - a, c - a])
        raise KeyError(name)

    def table(self, name: str, dtype=np.float32) -> np.ndarray:
        """Transposed per-face table (k, F) of one attribute: row j holds column j of
        `columns(name)` for every face, so a hit's attribute is one contiguous `take` per component."""
        key = (name, np.dtype(dtype).str)
        t = self._cache.get(key)
        if t is None:
            t = np.ascontiguousarray(self.columns(name).T, dtype=dtype)
            self._cache[key] = t
        return t

    def record(self, keys) -> tuple[int, dict[str, list[np.ndarray]], tuple | None]:
        """Per-face records of the per-hit attributes `keys` (some of RECORD's): one float32 array
        holding, for face i from element i * stride on, each key's `columns` values (int32 labels
        stored as their bits). Returns the stride, per key its columns as take sources (views of the
        records starting at that column, int32 views for labels: column j of face f is
        sources[key][j][f * stride]), and `packed`. A hit then reads one cache line of its face
        (stride = 16 values, 64 bytes, when the keys fit) where transposed tables cost one line per
        component: on a mesh larger than the cache, most of the gather time.

        face_id (the geometry's face index) rides along only where it costs no extra line: in a
        free column, or else packed with the part (or material) label into one int32,
        (label << bits) | face_id, when both fit (packed = (label key, bits)); otherwise it is left
        out and read from the face-order table."""
        names = [k for k in RECORD if k in keys and k != "face_id"]
        key = ("record",) + tuple(k for k in RECORD if k in keys)    # apart from the (name, dtype) keys of table
        rec = self._cache.get(key)
        if rec is None:
            at, width = {}, 0
            for k in names:
                at[k], width = width, width + RECORD[k][0]
            stride = -(-width // _LINE) * _LINE
            packed = None
            if "face_id" in keys and names:
                if width < stride:
                    at["face_id"] = width
                else:
                    packed = next(((k, b) for k in ("part", "material") if k in names
                                   for b in [self._packable(k)] if b), None)
            nf = len(self.faces)
            buf = np.zeros(nf * stride + _LINE, np.float32)
            start = (-buf.ctypes.data % (4 * _LINE)) // 4           # the first record on a line boundary
            table = buf[start:start + nf * stride].reshape(nf, stride)
            for k in at:
                cols, source = RECORD[k]
                if source is None:
                    label = self.labels(k)
                    if packed and packed[0] == k:
                        label = (label << packed[1]) | self.face_of
                    table.view(np.int32)[:, at[k]] = label
                else:
                    table[:, at[k]:at[k] + cols] = self.columns(source)
            flat = table.reshape(-1)
            sources = {k: [(flat if RECORD[k][1] else flat.view(np.int32))[at[k] + j:] for j in range(RECORD[k][0])]
                       for k in at}
            rec = self._cache[key] = (stride, sources, packed)
        return rec

    def _packable(self, label: str) -> int:
        """Bits of a face index when `label`'s values (all in [0, 2**(31 - bits))) and a face index
        fit in one non-negative int32 together; 0 when they do not."""
        bits = max(1, (len(self.faces) - 1).bit_length())
        values = self.labels(label)
        return bits if bits < 31 and values.min() >= 0 and int(values.max()) < 1 << (31 - bits) else 0

    def labels(self, name: str) -> np.ndarray:
        """int32 (F,) face_part, face_material or face_id (the geometry's face index), in face order."""
        if name == "face_id":
            return self.face_of
        t = self._cache.get(name)
        if t is None:
            src = self.geometry.face_part if name == "part" else self.geometry.face_material
            t = np.asarray(src, dtype=np.int32)
            if t.shape != (len(self.faces),):
                raise ValueError(f"geometry: face_{name} must have {len(self.faces)} entries, got shape {t.shape}")
            t = self._cache[name] = np.ascontiguousarray(t[self.face_of])
        return t

    def risky_normals(self) -> np.ndarray | None:
        """bool (F,) faces whose interpolated vertex normal can be (near) zero, or None if none.

        If every corner normal has a length in [0.5, 2] and every pair a non-negative dot product,
        |sum w_i n_i|^2 >= sum w_i^2 |n_i|^2 >= 0.25 / 3 for barycentric weights w (sum w_i^2 >= 1/3):
        the interpolated normal stays far from zero, float32 rounding included, and needs neither the
        zero-length guard nor the geometric-normal fallback; only the other faces are checked at run
        time. (Corner normals of very different lengths could cancel in float32 differences.)
        """
        if "risky" not in self._cache:
            c = self.columns("n")
            n0, n1, n2 = c[:, 0:3], c[:, 0:3] + c[:, 3:6], c[:, 0:3] + c[:, 6:9]
            ln = [np.sqrt(np.sum(x * x, axis=1)) for x in (n0, n1, n2)]
            dots = [np.sum(a * b, axis=1) for a, b in ((n0, n1), (n0, n2), (n1, n2))]
            risky = (np.minimum(np.minimum(ln[0], ln[1]), ln[2]) < 0.5) | \
                    (np.maximum(np.maximum(ln[0], ln[1]), ln[2]) > 2.0) | \
                    (np.minimum(np.minimum(dots[0], dots[1]), dots[2]) < 0)
            self._cache["risky"] = risky if risky.any() else None
        return self._cache["risky"]
