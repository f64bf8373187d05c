"""Visibility: primary and shadow rays against one triangle soup, with embreex called directly.

Embree works in float32. Two things keep that exact enough (SHADING.md section 5):
- a mesh far from the origin (centre farther away than its own diagonal) is re-centred: vertices
  are translated by `offset` (the bounds centre) in float64 before the float32 conversion, and
  every ray origin is translated the same way (again in float64) before it reaches Embree;
- shadow rays start on the surface offset along the geometric normal by `shadow_eps`, scaled to
  the mesh size and to the float32 spacing of the re-centred coordinates.

Rays are split into contiguous chunks over a shared thread pool (reference_shading.parallel;
embreex and numpy release the GIL); every ray is independent, so results do not depend on the
number of threads. The Embree scene is committed once, in the constructor, before any thread
touches it.

Hit attributes use Embree's barycentrics: p = (1 - u - v) v0 + u v1 + v v2 for face (v0, v1, v2),
gathered from per-face records (each face's float32 attributes in one 64-byte cache line; float64
positions from a transposed table) into column-major arrays; `gbuffer(compact=True)` keeps them per
hit (what the renderer reads). Inside, faces are in Morton order of their centroids (nearby hits
read nearby records); every face id that leaves this module is the geometry's. Coverage alone
(want={"hit"}) asks Embree's occlusion query: any hit decides it. Where the optional compiled kernel
is built (reference_shading.kernel), it reads a cast's hits in one pass instead of numpy's ~40, with
the same bits.
"""
from __future__ import annotations

import os
import threading
from dataclasses import dataclass

import cv2
import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from . import kernel, parallel
from .scene import Geometry

GBUFFER_KEYS = ("hit", "t", "face_id", "position", "geometric_normal", "normal", "uv", "part", "material")
_CHUNK = 1 << 15          # rays (or hits) per work item: keeps the per-chunk numpy temporaries in cache
_READ = 1 << 15           # hits interpolated at a time: their temporaries (~40 bytes a hit) stay in the 2 MB L2,
                          # and numpy's fixed cost (~35 us a run of ~40 calls) stays small (16k: 1 % slower)
_CAST = 1 << 17           # rays per Embree call of a G-buffer: its output (28 bytes a ray) stays in cache, and
                          # fewer calls than 32k pieces (each costs a pool hand-off and embreex's set-up)
# per-hit arrays of gbuffer(compact=True): key -> (components, 0 for a 1-D array; dtype)
_PER_HIT = {"t": (0, np.float32), "face_id": (0, np.int32), "position": (3, np.float64),
            "geometric_normal": (3, np.float32), "normal": (3, np.float32), "uv": (2, np.float32),
            "part": (0, np.int32), "material": (0, np.int32)}

# per-face record columns of the float32 and int32 per-hit attributes, in record order:
# key -> (columns, source in Visibility._columns, or None for an int32 label)
_RECORD = {"normal": (9, "n"), "uv": (6, "uv"), "geometric_normal": (3, "ng"), "part": (1, None), "material": (1, None),
           "face_id": (1, None)}
_LINE = 16                # float32 values in a 64-byte cache line: records are whole lines, on line boundaries


@dataclass
class Hits:
    """Result of `Visibility.intersect` for N rays.

    hit bool (N,); t float32 (N,) distance along the ray in units of |dir| (inf on a miss);
    face int32 (N,) triangle index, -1 on a miss; u, v float32 (N,) Embree barycentrics
    (p = (1-u-v) v0 + u v1 + v v2), 0 on a miss.
    """

    hit: np.ndarray
    t: np.ndarray
    face: np.ndarray
    u: np.ndarray
    v: np.ndarray


def _unit_rows(a: np.ndarray) -> np.ndarray:
    """Rows of a scaled to unit length; zero, NaN or infinite rows become 0."""
    n = np.sqrt(a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1] + a[:, 2] * a[:, 2])
    ok = np.isfinite(n) & (n > 0)
    out = np.zeros_like(a)
    out[ok] = a[ok] / n[ok, None]
    return out


def _morton_order(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Indices that sort (N,3) points (within the box lo..hi) along a Z-order curve of 1024^3 cells:
    points near each other in space end up near each other in the order. Ties keep input order."""
    cells = np.clip((points - lo) / np.maximum(hi - lo, 1e-300) * 1024, 0, 1023).astype(np.uint64)
    code = np.zeros(len(points), np.uint64)
    for bit in range(10):                                  # interleave x, y, z bit by bit
        for axis in range(3):
            code |= ((cells[:, axis] >> np.uint64(bit)) & np.uint64(1)) << np.uint64(3 * bit + axis)
    return np.argsort(code, kind="stable")


_RAMP = np.arange(0, dtype=np.intp)


def _ramp(n: int) -> np.ndarray:
    """0, 1, ..., at least n - 1 (intp), shared and read-only (one array, grown when asked for more)."""
    global _RAMP
    ramp = _RAMP
    if len(ramp) < n:
        ramp = np.arange(n, dtype=np.intp)
        ramp.flags.writeable = False
        _RAMP = ramp
    return ramp


def _writable_f32(a: np.ndarray) -> np.ndarray:
    """C-contiguous float32, copied only when needed (embreex rejects read-only buffers)."""
    a = np.ascontiguousarray(a, dtype=np.float32)
    return a if a.flags.writeable else a.copy()


def _interpolate(src, f: np.ndarray, u: np.ndarray, v: np.ndarray, cols: list[np.ndarray],
                 normalize: bool = False, nonzero: bool = False, tmp: np.ndarray | None = None) -> None:
    """cols[j] = base_j + u e1_j + v e2_j for the hits' rows f (intp), where src[j], src[k+j] and
    src[2k+j] (k = len(cols)) are 1-D arrays whose element f holds a hit's base, edge-1 and edge-2
    value: the rows of a transposed per-face table (f = face), or views into per-face records
    starting at those columns (f = face * record stride). cols are contiguous 1-D arrays of the
    tables' dtype, like u and v, written in place (take's "wrap" mode only skips the bounds check:
    f is never negative or past the end). normalize=True scales each (x_0 .. x_k-1) to unit
    length (zero rows stay 0; nonzero=True when no length can be zero skips that guard). tmp: an
    optional scratch array like cols[0] (memory reused from run to run stays in cache).

    Elementwise, no matmul. OpenCV's accumulateProduct (x += a b, fused: one rounding) does in one
    pass what numpy does in two; its result does not depend on where an element sits in the array
    (tested), so it keeps the G-buffer independent of the chunking. (cv2.magnitude does not: its
    vector body and scalar tail round differently.)"""
    k = len(cols)
    y = np.empty_like(cols[0]) if tmp is None else tmp
    for j, x in enumerate(cols):
        src[j].take(f, out=x, mode="wrap")
        src[k + j].take(f, out=y, mode="wrap")
        cv2.accumulateProduct(y, u, x)
        src[2 * k + j].take(f, out=y, mode="wrap")
        cv2.accumulateProduct(y, v, x)
    if normalize:
        inv = np.multiply(cols[0], cols[0], out=y)
        for x in cols[1:]:
            cv2.accumulateProduct(x, x, inv)
        np.sqrt(inv, out=inv)
        if not nonzero:
            np.maximum(inv, inv.dtype.type(1e-30), out=inv)
        for x in cols:
            x /= inv


class Visibility:
    """Ray queries against `geometry`, built once.

    offset (3,) float64: the translation applied to vertices and ray origins before Embree (zero
    for a mesh near the origin). shadow_eps (float, world units): the shadow-ray offset,
    1e-4 * bounds diagonal + 8 * float32 spacing of the largest |re-centred coordinate|.
    threads: default os.cpu_count().
    """

    def __init__(self, geometry: Geometry, threads: int | None = None):
        V = np.asarray(geometry.vertices, dtype=np.float64)
        F = np.asarray(geometry.faces)
        if V.ndim != 2 or V.shape[1] != 3:
            raise ValueError(f"geometry: vertices must be (V,3), got shape {V.shape}")
        if F.size == 0:
            raise ValueError("geometry: mesh has no faces")
        if F.ndim != 2 or F.shape[1] != 3:
            raise ValueError(f"geometry: faces must be (F,3), got shape {F.shape}")
        if not np.issubdtype(F.dtype, np.integer):
            raise ValueError(f"geometry: faces must be integer indices, got dtype {F.dtype}")
        if F.min() < 0 or F.max() >= len(V):
            raise ValueError(f"geometry: faces index vertices out of range [0, {len(V)})")
        used = V[np.unique(F)]
        if not np.all(np.isfinite(used)):
            raise ValueError("geometry: vertices must be finite (found NaN or infinite coordinates)")
        self.geometry = geometry
        self.threads = max(1, int(threads if threads is not None else (os.cpu_count() or 1)))
        lo, hi = used.min(axis=0), used.max(axis=0)
        centre = (lo + hi) / 2.0
        self.diagonal = float(np.linalg.norm(hi - lo))
        far = float(np.abs(centre).max()) > self.diagonal
        self.offset = centre if far else np.zeros(3)
        self._shifted = bool(far)
        local = V - self.offset
        max_coord = float(np.abs(local[np.unique(F)]).max())
        self.shadow_eps = 1e-4 * self.diagonal + 8.0 * float(np.spacing(np.float32(max_coord)))
        if self.shadow_eps == 0.0:
            self.shadow_eps = float(np.spacing(np.float32(1.0)))
        # faces in Morton order of their centroids (Embree and every per-face table see this order;
        # results map back through _face_of): consecutive hits then read nearby face records
        self._face_of = _morton_order(V[F].mean(axis=1), lo, hi).astype(np.int32)
        self._faces = np.ascontiguousarray(F[self._face_of], dtype=np.int32)
        self._vertices = V
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(self._scene, np.ascontiguousarray(local, dtype=np.float32), self._faces)
        # embreex commits lazily on the first run: trigger it now, before any threading
        self._scene.run(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32))
        self._tables: dict[str, np.ndarray] = {}

    # ---------------------------------------------------------------- per-face tables (built lazily)
    def _columns(self, name: str) -> np.ndarray:
        """(F, k) float64 per-face columns of one attribute (no zero row)."""
        g, F, V = self.geometry, self._faces, self._vertices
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

    def _table(self, name: str, dtype=np.float32) -> np.ndarray:
        """Transposed per-face table (k, F) of one attribute: row j holds column j of
        `_columns(name)` for every face, so a hit's attribute is one contiguous `take` per component."""
        key = (name, np.dtype(dtype).str)
        t = self._tables.get(key)
        if t is None:
            t = np.ascontiguousarray(self._columns(name).T, dtype=dtype)
            self._tables[key] = t
        return t

    def _record(self, keys) -> tuple[int, dict[str, list[np.ndarray]], tuple | None]:
        """Per-face records of the per-hit attributes `keys` (some of _RECORD's): one float32 array
        holding, for face i from element i * stride on, each key's `_columns` values (int32 labels
        stored as their bits). Returns the stride, per key its columns as take sources (views of the
        records starting at that column, int32 views for labels: column j of face f is
        sources[key][j][f * stride]), and `packed`. A hit then reads one cache line of its face
        (stride = 16 values, 64 bytes, when the keys fit) where transposed tables cost one line per
        component: on a mesh larger than the cache, most of the gather time.

        face_id (the geometry's face index) rides along only where it costs no extra line: in a
        free column, or else packed with the part (or material) label into one int32,
        (label << bits) | face_id, when both fit (packed = (label key, bits)); otherwise it is left
        out and read from the face-order table."""
        names = [k for k in _RECORD if k in keys and k != "face_id"]
        key = ("record",) + tuple(k for k in _RECORD if k in keys)    # apart from the (name, dtype) keys of _table
        rec = self._tables.get(key)
        if rec is None:
            at, width = {}, 0
            for k in names:
                at[k], width = width, width + _RECORD[k][0]
            stride = -(-width // _LINE) * _LINE
            packed = None
            if "face_id" in keys and names:
                if width < stride:
                    at["face_id"] = width
                else:
                    packed = next(((k, b) for k in ("part", "material") if k in names
                                   for b in [self._packable(k)] if b), None)
            nf = len(self._faces)
            buf = np.zeros(nf * stride + _LINE, np.float32)
            start = (-buf.ctypes.data % (4 * _LINE)) // 4           # the first record on a line boundary
            table = buf[start:start + nf * stride].reshape(nf, stride)
            for k in at:
                cols, source = _RECORD[k]
                if source is None:
                    label = self._labels(k)
                    if packed and packed[0] == k:
                        label = (label << packed[1]) | self._face_of
                    table.view(np.int32)[:, at[k]] = label
                else:
                    table[:, at[k]:at[k] + cols] = self._columns(source)
            flat = table.reshape(-1)
            sources = {k: [(flat if _RECORD[k][1] else flat.view(np.int32))[at[k] + j:] for j in range(_RECORD[k][0])]
                       for k in at}
            rec = self._tables[key] = (stride, sources, packed)
        return rec

    def _packable(self, label: str) -> int:
        """Bits of a face index when `label`'s values (all in [0, 2**(31 - bits))) and a face index
        fit in one non-negative int32 together; 0 when they do not."""
        bits = max(1, (len(self._faces) - 1).bit_length())
        values = self._labels(label)
        return bits if bits < 31 and values.min() >= 0 and int(values.max()) < 1 << (31 - bits) else 0

    def _labels(self, name: str) -> np.ndarray:
        """int32 (F,) face_part, face_material or face_id (the geometry's face index), in face order."""
        if name == "face_id":
            return self._face_of
        t = self._tables.get(name)
        if t is None:
            src = self.geometry.face_part if name == "part" else self.geometry.face_material
            t = np.asarray(src, dtype=np.int32)
            if t.shape != (len(self._faces),):
                raise ValueError(f"geometry: face_{name} must have {len(self._faces)} entries, got shape {t.shape}")
            t = self._tables[name] = np.ascontiguousarray(t[self._face_of])
        return t

    def _risky_normals(self) -> np.ndarray | None:
        """bool (F,) faces whose interpolated vertex normal can be (near) zero, or None if none.

        If every corner normal has a length in [0.5, 2] and every pair a non-negative dot product,
        |sum w_i n_i|^2 >= sum w_i^2 |n_i|^2 >= 0.25 / 3 for barycentric weights w (sum w_i^2 >= 1/3):
        the interpolated normal stays far from zero, float32 rounding included, and needs neither the
        zero-length guard nor the geometric-normal fallback; only the other faces are checked at run
        time. (Corner normals of very different lengths could cancel in float32 differences.)
        """
        if "risky" not in self._tables:
            c = self._columns("n")
            n0, n1, n2 = c[:, 0:3], c[:, 0:3] + c[:, 3:6], c[:, 0:3] + c[:, 6:9]
            ln = [np.sqrt(np.sum(x * x, axis=1)) for x in (n0, n1, n2)]
            dots = [np.sum(a * b, axis=1) for a, b in ((n0, n1), (n0, n2), (n1, n2))]
            risky = (np.minimum(np.minimum(ln[0], ln[1]), ln[2]) < 0.5) | \
                    (np.maximum(np.maximum(ln[0], ln[1]), ln[2]) > 2.0) | \
                    (np.minimum(np.minimum(dots[0], dots[1]), dots[2]) < 0)
            self._tables["risky"] = risky if risky.any() else None
        return self._tables["risky"]

    # ---------------------------------------------------------------- ray preparation and threading
    @staticmethod
    def _checked_origins(origins) -> np.ndarray:
        o = np.asarray(origins)
        if o.ndim != 2 or o.shape[1] != 3:
            raise ValueError(f"visibility: origins must be (N,3), got shape {o.shape}")
        return o

    def _local_origins(self, origins) -> np.ndarray:
        o = self._checked_origins(origins)
        if self._shifted:
            return np.ascontiguousarray(o.astype(np.float64, copy=False) - self.offset, dtype=np.float32)
        return _writable_f32(o)

    @staticmethod
    def _dirs(dirs, n: int) -> np.ndarray:
        d = _writable_f32(np.asarray(dirs))
        if d.shape != (n, 3):
            raise ValueError(f"visibility: dirs must be ({n},3) like origins, got shape {d.shape}")
        return d

    def _map(self, fn, n: int) -> None:
        """Run fn(start, stop) over contiguous near-equal chunks of at most _CHUNK items, on the pool
        when threads > 1."""
        parallel.run(fn, parallel.balanced_spans(n, self.threads, _CHUNK), self.threads)

    def close(self) -> None:
        """Nothing to release (the thread pool is shared, reference_shading.parallel); kept so that
        callers can close a Visibility when they are done with it."""

    # ---------------------------------------------------------------- queries
    def intersect(self, origins, dirs) -> Hits:
        """Closest hit per ray (world-space origins, any float dtype; dirs need not be unit)."""
        o = self._local_origins(origins)
        n = len(o)
        d = self._dirs(dirs, n)
        hit = np.empty(n, bool)
        t = np.empty(n, np.float32)
        face = np.empty(n, np.int32)
        u = np.empty(n, np.float32)
        v = np.empty(n, np.float32)

        def work(a, b):
            r = self._scene.run(o[a:b], d[a:b], output=1)
            f = r["primID"]
            h = f >= 0
            hit[a:b] = h
            face[a:b] = np.where(h, self._face_of.take(np.maximum(f, 0)), -1)
            t[a:b] = np.where(h, r["tfar"], np.float32(np.inf))
            u[a:b] = np.where(h, r["u"], np.float32(0))
            v[a:b] = np.where(h, r["v"], np.float32(0))

        self._map(work, n)
        return Hits(hit, t, face, u, v)

    def gbuffer(self, origins, dirs, want: set[str] | None = None, *, local: bool = False,
                compact: bool = False) -> dict:
        """Per-ray G-buffer arrays; misses get 0 (or -1 for indices).

        Keys (only those in `want`; None = all of GBUFFER_KEYS):
          hit bool; t float32 (inf on a miss); face_id int32;
          position float64 (.,3) world, from barycentrics of the float64 vertices (not o + t d);
          geometric_normal float32 (.,3) unit face normal flipped to face the ray (dot(ng, dir) <= 0);
          normal float32 (.,3) interpolated vertex normal, normalized; where that is zero-length
            or NaN, the geometric normal. It is NOT flipped towards ng: at silhouettes it may face
            away from the eye (n.v < 0), which the shading models must handle (SHADING.md section 5);
          uv float32 (.,2) interpolated (zeros if the mesh has none);
          part int32 geometry.face_part[face]; material int32 geometry.face_material[face].
        compact=False: every array has one entry per ray (N). compact=True: "hit" is (N,) and
        "index" (M,) int64 holds the rays that hit, in order; every other array has one entry per
        hit (M) - what the renderer shades, without scattering into and gathering from N-sized
        arrays; they are the first M rows of arrays sized for N hits (views: untouched pages cost
        nothing). The (.,3) and (.,2) arrays are column-major (each component contiguous).
        local=True: `origins` are already re-centred float32 (world minus `offset`, as
        camera.primary_rays(camera, origin=vis.offset) makes them) and go to Embree as they are.
        """
        want = set(GBUFFER_KEYS) if want is None else set(want)
        unknown = want - set(GBUFFER_KEYS)
        if unknown:
            raise ValueError(f"visibility: unknown gbuffer keys {sorted(unknown)}; expected some of {list(GBUFFER_KEYS)}")
        o = _writable_f32(self._checked_origins(origins)) if local else self._local_origins(origins)
        n = len(o)
        d = self._dirs(dirs, n)
        if want <= {"hit"}:                     # coverage alone: any hit will do (Embree's occlusion query)
            hit = self._any_hit(o, d)
            index = np.flatnonzero(hit)
            hits = {}
        else:
            hit, index, hits = self._closest_hits(o, d, want)
        if compact:
            return {"hit": hit, "index": index, **{k: x for k, x in hits.items() if k in want}}
        out = {"hit": hit} if "hit" in want else {}
        for k, x in hits.items():
            fill = np.inf if k == "t" else (-1 if k in ("part", "material", "face_id") else 0)
            dense = np.full((n,) + x.shape[1:], fill, x.dtype, order="F")
            if x.ndim == 1:
                dense[index] = x
            else:
                for j in range(x.shape[1]):
                    dense[:, j][index] = x[:, j]
            out[k] = dense
        return out

    def _closest_hits(self, o, d, want) -> tuple[np.ndarray, np.ndarray, dict]:
        """hit (N,), index (M,) of the rays that hit, and the per-hit attributes in `want`.

        Rays go to Embree _CAST at a time, and each cast's hits are read out of its output and
        interpolated _READ at a time while both are still in cache, into per-hit arrays sized for N
        hits (pages that are never written are never touched). On one thread each cast's hits follow
        the previous cast's. On more, the casts run on the pool (Embree releases the GIL), and one
        thread at a time reads finished casts, in ray order (so every hit's row is known), while
        the others go on casting: numpy holds the GIL between its calls, so two threads reading at
        once would only take turns at it.
        """
        n = len(o)
        interpolated = bool(want & {"position", "normal", "uv"})      # the barycentrics are read
        hit = np.empty(n, bool)
        index = np.empty(n, np.intp)
        out = {k: np.empty((n, c) if c else n, dt, order="F") for k, (c, dt) in _PER_HIT.items() if k in want}
        rest = {k: x for k, x in out.items() if k != "t"}     # the per-hit arrays read from the records
        size = min(n, max(_CAST, _CHUNK))       # the most hits of one cast, and so of one run
        ramp = _ramp(size)
        compiled = self._compiled_reader(rest, out.get("t"), d, hit, index)
        if rest and not compiled:                # per-run temporaries, reused (one thread reads at a time)
            fill = self._attribute_filler(rest, d, index, size)
            face_all, u_all, v_all = np.empty(size, np.int32), np.empty(size, np.float32), np.empty(size, np.float32)

        def cast(a, b) -> tuple:               # rays [a, b): Embree's output, and which rays hit
            r = self._scene.run(o[a:b], d[a:b], output=1)
            return a, r, None if compiled else np.greater_equal(r["primID"], 0, out=hit[a:b])

        def read_cast(a, r, h, at) -> int:       # its hits -> rows at, at + 1, ..., ~_READ at a time
            if compiled:                         # the hit mask too, in the same pass
                return compiled(a, r, at)
            hits = ramp[:len(h)][h]              # the cast's rays that hit: one scan of its mask, then takes
            for s, e in parallel.nearest_spans(len(hits), _READ):
                read(r, hits[s:e], a, at + s)
            return len(hits)

        def read(r, i, a, at) -> None:           # hits on rays a + i (i within the cast at ray a) -> rows at, ...
            m = len(i)                           # (take's "wrap" mode only skips the bounds check: i is in range)
            np.add(i, a, out=index[at:at + m])
            if "t" in out:
                r["tfar"].take(i, out=out["t"][at:at + m], mode="wrap")
            if rest:
                face = r["primID"].take(i, out=face_all[:m], mode="wrap")     # Visibility's face order
                u = r["u"].take(i, out=u_all[:m], mode="wrap") if interpolated else None
                v = r["v"].take(i, out=v_all[:m], mode="wrap") if interpolated else None
                fill(at, face, u, v)

        if self.threads == 1 or n <= _CHUNK:
            m = 0
            for a, b in parallel.spans(n, _CAST):
                m += read_cast(*cast(a, b), m)
        else:
            # at least 4 pieces a thread where that leaves them >= _CHUNK rays: hits are uneven over
            # an image, and the pool hands the next piece to whichever thread is free
            pieces = parallel.balanced_spans(n, self.threads, min(_CAST, max(_CHUNK, -(-n // (4 * self.threads)))))
            order = {a: i for i, (a, _) in enumerate(pieces)}
            cast_done: dict[int, tuple] = {}        # piece number -> its cast, until it is read
            read_upto = [0, 0]                     # the next piece to read, and its first row
            reader = threading.Lock()

            def drain():                           # read finished casts in ray order, unless a thread is reading
                while read_upto[0] in cast_done and reader.acquire(blocking=False):
                    try:
                        while read_upto[0] in cast_done:
                            a, r, h = cast_done.pop(read_upto[0])
                            read_upto[1] += read_cast(a, r, h, read_upto[1])
                            read_upto[0] += 1
                    finally:
                        reader.release()

            def work(a, b):
                cast_done[order[a]] = cast(a, b)
                drain()

            parallel.run(work, pieces, self.threads)
            drain()
            m = read_upto[1]
        return hit, index[:m], {k: x[:m] for k, x in out.items()}

    def _any_hit(self, o, d) -> np.ndarray:
        """bool (N,): the ray hits something (Embree's occlusion query; embreex's default tfar, 1e37)."""
        n = len(o)
        hit = np.empty(n, bool)

        def work(a, b):
            hit[a:b] = self._scene.run(o[a:b], d[a:b], query="OCCLUDED") >= 0

        self._map(work, n)
        return hit

    def _layout(self, out):
        """How the per-hit arrays `out` (keys of _PER_HIT other than t) are read: no_uv (uv wanted
        from a mesh without uv: zeros), the per-face record (stride, columns, packed: see _record),
        risky (_risky_normals, when the normal is wanted) and the labels read by a take of their
        own (not packed with the face id)."""
        no_uv = "uv" in out and self.geometry.uv is None
        keys = [k for k in out if k in _RECORD and not (k == "uv" and no_uv)]
        stride, columns, packed = self._record(keys) if set(keys) - {"face_id"} else (0, {}, None)
        risky = self._risky_normals() if "normal" in out else None
        labels = [k for k in ("part", "material", "face_id") if k in out and not (packed and k in (packed[0], "face_id"))]
        return no_uv, stride, columns, packed, risky, labels

    def _compiled_reader(self, out, t, d, hit, index):
        """read(a, r, at) -> hits: the cast of rays a, a + 1, ... (Embree's output r) read by the
        compiled kernel (reference_shading.kernel) into hit, index, t and the per-hit arrays `out`
        from row `at` on; the same bits as the numpy path. None when the kernel is not built."""
        if kernel.LIB is None or np.dtype(np.intp).itemsize != 8:
            return None
        no_uv, stride, columns, packed, risky, labels = self._layout(out)
        cols = {k: [x[:, j] for j in range(x.shape[1])] if x.ndim == 2 else [x] for k, x in out.items()}
        ops = []
        if packed:
            ops.append(kernel.op(kernel.PACKED, columns[packed[0]][0], stride, dst=(out[packed[0]], out["face_id"]),
                                 bits=packed[1]))
        for k in labels:
            src, fs = (columns[k][0], stride) if k in columns else (self._face_of, 1)
            ops.append(kernel.op(kernel.LABEL, src, fs, dst=cols[k]))
        if "position" in out:
            pos = self._table("pos", np.float64)
            ops.append(kernel.op(kernel.POSITION, pos, 1, pos.shape[1], cols["position"]))
        ng = (columns["geometric_normal"][0], stride, 1) if "geometric_normal" in columns else None
        if ng:
            ops.append(kernel.op(kernel.FACING, *ng, dst=cols["geometric_normal"]))
        if "normal" in out:
            if risky is not None and ng is None:
                ng = (self._table("ng"), 1, len(self._faces))
            ops.append(kernel.op(kernel.NORMAL, columns["normal"][0], stride, 1, cols["normal"],
                                 flags=kernel.GUARD if risky is not None else 0,
                                 risky=None if risky is None else risky.view(np.uint8), ng=ng))
        if "uv" in out:
            ops.append(kernel.op(kernel.ZERO2, dst=cols["uv"]) if no_uv else
                       kernel.op(kernel.UV, columns["uv"][0], stride, 1, cols["uv"]))
        ops = (kernel.Op * len(ops))(*ops)
        t_at = kernel.address(t) if t is not None else None

        def read(a, r, at, _alive=(risky, columns)) -> int:     # _alive: arrays the ops point into
            prim, tfar, u, v = r["primID"], r["tfar"], r["u"], r["v"]
            if not (prim.dtype == np.int32 and tfar.dtype == u.dtype == v.dtype == np.float32
                    and all(x.flags.c_contiguous and x.shape == prim.shape for x in (prim, tfar, u, v))):
                raise TypeError("visibility: embreex returned hit arrays of an unexpected type or layout")
            return kernel.LIB.rk_read_cast(len(prim), a, at, prim.ctypes.data, tfar.ctypes.data, u.ctypes.data,
                                           v.ctypes.data, d.ctypes.data, kernel.address(hit, a), index.ctypes.data,
                                           t_at, ops, len(ops))

        return read

    def _attribute_filler(self, out, d, index, size: int):
        """fill(at, face, u, v): rows at .. at + M of the per-hit arrays `out` (a subset of
        _PER_HIT's keys other than t, each sized for every hit) for hits on faces `face` (M,) int32
        (Visibility's order, M <= size) at barycentrics u, v (None when no interpolated attribute
        is wanted); d the (N,3) ray directions, index the rays that hit, by row. What does not
        change from run to run (record, column views, scratch) is set up here, once a call."""
        no_uv, stride, columns, packed, risky, labels = self._layout(out)
        col = {k: [x[:, j] for j in range(x.shape[1])] for k, x in out.items() if x.ndim == 2}
        fr_all = np.empty(size, np.intp) if columns else None
        y_all = np.empty(size, np.float32)

        def facing_normal(src, ff, rows, into):   # unit face normal (element ff of src), flipped to face the ray
            dd = d.take(rows, axis=0)
            for j in range(3):
                src[j].take(ff, out=into[j], mode="wrap")
            s = into[0] * dd[:, 0]
            s += into[1] * dd[:, 1]
            s += into[2] * dd[:, 2]
            flip = np.float32(1) - np.float32(2) * (s > 0)      # -1 where the face points away from the eye
            for x in into:
                x *= flip
            return into

        def fill(at, face, u, v) -> None:
            m = len(face)
            if m == 0:
                return
            e = at + m
            fr = np.multiply(face, stride, out=fr_all[:m]) if columns else None   # each hit's face record
            f = face.astype(np.intp) if "position" in out or risky is not None else None
            if packed:                        # (label << bits) | face_id in one column
                label, bits = packed
                fid = out["face_id"][at:e]
                columns[label][0].take(fr, out=fid, mode="wrap")
                np.right_shift(fid, bits, out=out[label][at:e])
                np.bitwise_and(fid, (1 << bits) - 1, out=fid)
            for k in labels:
                if k in columns:
                    columns[k][0].take(fr, out=out[k][at:e], mode="wrap")
                else:                         # face_id without a record column: the face-order table
                    self._face_of.take(face, out=out[k][at:e], mode="wrap")
            if "position" in out:             # float64: p = v0 + u (v1 - v0) + v (v2 - v0)
                _interpolate(self._table("pos", np.float64), f, u.astype(np.float64), v.astype(np.float64),
                             [x[at:e] for x in col["position"]])
            ng = None
            if "geometric_normal" in out:
                ng = facing_normal(columns["geometric_normal"], fr, index[at:e], [x[at:e] for x in col["geometric_normal"]])
            if "normal" in out:               # n = n0 + u (n1 - n0) + v (n2 - n0), normalized
                nn = [x[at:e] for x in col["normal"]]
                _interpolate(columns["normal"], fr, u, v, nn, normalize=True, nonzero=risky is None, tmp=y_all[:m])
                if risky is not None:         # zero-length or NaN -> geometric normal
                    rows = np.flatnonzero(risky.take(f))
                    if len(rows):
                        ln2 = nn[0][rows] ** 2 + nn[1][rows] ** 2 + nn[2][rows] ** 2
                        rows = rows[~(np.abs(ln2 - np.float32(1)) < np.float32(1e-2))]
                        if len(rows):
                            fb = [x[rows] for x in ng] if ng is not None else \
                                facing_normal(self._table("ng"), f[rows], index[at:e][rows],
                                              [np.empty(len(rows), np.float32) for _ in range(3)])
                            for j in range(3):
                                nn[j][rows] = fb[j]
            if "uv" in out:                   # uv = uv0 + u (uv1 - uv0) + v (uv2 - uv0); zeros without uv
                if no_uv:
                    out["uv"][at:e] = 0
                else:
                    _interpolate(columns["uv"], fr, u, v, [x[at:e] for x in col["uv"]], tmp=y_all[:m])

        return fill

    def occluded(self, origins, dirs, tmax) -> np.ndarray:
        """bool (N,): True where something lies along the ray within (0, tmax).

        tmax: scalar or (N,), in units of |dir|; np.inf for directional lights.
        """
        o = self._local_origins(origins)
        n = len(o)
        d = self._dirs(dirs, n)
        tm = np.array(np.broadcast_to(np.asarray(tmax, dtype=np.float32), (n,)), dtype=np.float32)
        if np.isnan(tm).any():
            raise ValueError("visibility: tmax must not be NaN")
        res = np.empty(n, bool)

        def work(a, b):
            res[a:b] = self._scene.run(o[a:b], d[a:b], dists=tm[a:b], query="OCCLUDED") >= 0

        self._map(work, n)
        return res

    def shadow_origins(self, position, geometric_normal) -> np.ndarray:
        """Shadow-ray origins: position + shadow_eps * geometric_normal (world space).

        Returns float32 when the mesh is not re-centred (offset = 0) and float64 otherwise, so the
        offset survives to the float64 -> local float32 conversion inside the queries.
        """
        p = np.asarray(position, dtype=np.float64)
        g = np.asarray(geometric_normal, dtype=np.float64)
        o = p + self.shadow_eps * g
        return o if self._shifted else o.astype(np.float32)
