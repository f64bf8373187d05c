"""Visibility: primary and shadow rays against one triangle soup, with embreex called directly.

Embree works in float32. Two things keep that exact enough (SHADING.md section 5):
- a mesh far from the origin (centre farther away than its own diagonal) is re-centred: vertices
  are translated by `offset` (the bounds centre) in float64 before the float32 conversion, and
  every ray origin is translated the same way (again in float64) before it reaches Embree;
- shadow rays start on the surface offset along the geometric normal by `shadow_eps`, scaled to
  the mesh size and to the float32 spacing of the re-centred coordinates.

Rays are split into contiguous chunks over a thread pool (embreex and numpy release the GIL);
every ray is independent, so results do not depend on the number of threads. The Embree scene is
committed once, in the constructor, before any thread touches it.

Hit attributes use Embree's barycentrics: p = (1 - u - v) v0 + u v1 + v v2 for face (v0, v1, v2).
"""
from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from .scene import Geometry

GBUFFER_KEYS = ("hit", "t", "face_id", "position", "geometric_normal", "normal", "uv", "part", "material")
_CHUNK = 1 << 15          # rays per work item: keeps the per-chunk numpy temporaries in cache
_COMPACT_BELOW = 0.7      # hit fraction of a chunk below which attributes are computed on hits only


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


def _writable_f32(a: np.ndarray) -> np.ndarray:
    """C-contiguous float32, copied only when needed (embreex rejects read-only buffers)."""
    a = np.ascontiguousarray(a, dtype=np.float32)
    return a if a.flags.writeable else a.copy()


def _interpolate(g: np.ndarray, col: int, k: int, u: np.ndarray, v: np.ndarray,
                 normalize: bool = False) -> list[np.ndarray]:
    """Components j < k of g[:, col+j] + u g[:, col+k+j] + v g[:, col+2k+j] (base, edge 1, edge 2
    columns of a gathered row table), as k contiguous 1-D arrays; normalize=True scales each row
    to unit length (zero rows stay 0). Elementwise numpy, no matmul."""
    comps = []
    for j in range(k):
        x = g[:, col + k + j] * u
        x += g[:, col + 2 * k + j] * v
        x += g[:, col + j]
        comps.append(x)
    if normalize:
        inv = comps[0] * comps[0]
        for x in comps[1:]:
            inv += x * x
        np.sqrt(inv, out=inv)
        np.maximum(inv, inv.dtype.type(1e-30), out=inv)
        np.divide(inv.dtype.type(1), inv, out=inv)
        for x in comps:
            x *= inv
    return comps


def _with_zero_row(a: np.ndarray) -> np.ndarray:
    """a with one zero row appended, so that index -1 (a miss) gathers zeros."""
    z = np.zeros((1,) + a.shape[1:], dtype=a.dtype)
    return np.ascontiguousarray(np.concatenate([a, z]))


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
        self._faces = np.ascontiguousarray(F, dtype=np.int32)
        self._vertices = V
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(self._scene, np.ascontiguousarray(local, dtype=np.float32), self._faces)
        # embreex commits lazily on the first run: trigger it now, before any threading
        self._scene.run(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32))
        self._tables: dict[str, np.ndarray] = {}
        self._pool = None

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

    def _table(self, names: tuple[str, ...], dtype=np.float32) -> np.ndarray:
        """Row table (F+1, sum k) of the named attributes side by side, with a trailing zero row,
        so one `take` gathers every attribute of a hit and index -1 (a miss) gathers zeros."""
        key = (names, np.dtype(dtype).str)
        t = self._tables.get(key)
        if t is None:
            t = _with_zero_row(np.hstack([self._columns(n) for n in names]).astype(dtype))
            self._tables[key] = t
        return t

    def _labels(self, name: str) -> np.ndarray:
        """int32 (F+1,) face_part or face_material with -1 appended (index -1 = miss)."""
        t = self._tables.get(name)
        if t is None:
            src = self.geometry.face_part if name == "part" else self.geometry.face_material
            t = np.append(np.asarray(src, dtype=np.int32), np.int32(-1))
            if len(t) != len(self._faces) + 1:
                raise ValueError(f"geometry: face_{name} must have {len(self._faces)} entries, got {len(t) - 1}")
            self._tables[name] = t
        return t

    def _risky_normals(self) -> np.ndarray | None:
        """bool (F+1,) faces whose interpolated vertex normal can be (near) zero, or None if none.

        If every corner normal has length >= 1e-12 and every pair has a non-negative dot product,
        |sum w_i n_i|^2 >= sum w_i^2 |n_i|^2 > 0 for barycentric weights w, so the interpolated
        normal cannot vanish; only the other faces need the geometric-normal fallback at run time.
        """
        if "risky" not in self._tables:
            c = self._columns("n")
            n0, n1, n2 = c[:, 0:3], c[:, 0:3] + c[:, 3:6], c[:, 0:3] + c[:, 6:9]
            ln = [np.sqrt(np.sum(x * x, axis=1)) for x in (n0, n1, n2)]
            dots = [np.sum(a * b, axis=1) for a, b in ((n0, n1), (n0, n2), (n1, n2))]
            risky = (np.minimum(np.minimum(ln[0], ln[1]), ln[2]) < 1e-12) | \
                    (np.minimum(np.minimum(dots[0], dots[1]), dots[2]) < 0)
            self._tables["risky"] = np.append(risky, False) if risky.any() else None
        return self._tables["risky"]

    # ---------------------------------------------------------------- ray preparation and threading
    def _local_origins(self, origins) -> np.ndarray:
        o = np.asarray(origins)
        if o.ndim != 2 or o.shape[1] != 3:
            raise ValueError(f"visibility: origins must be (N,3), got shape {o.shape}")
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
        """Run fn(start, stop) over contiguous chunks, on the pool when threads > 1."""
        bounds = list(range(0, n, _CHUNK)) + [n]
        spans = list(zip(bounds[:-1], bounds[1:]))
        if self.threads == 1 or len(spans) == 1:
            for a, b in spans:
                fn(a, b)
            return
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=self.threads)
        for f in [self._pool.submit(fn, a, b) for a, b in spans]:
            f.result()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass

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
            face[a:b] = f
            t[a:b] = np.where(h, r["tfar"], np.float32(np.inf))
            u[a:b] = np.where(h, r["u"], np.float32(0))
            v[a:b] = np.where(h, r["v"], np.float32(0))

        self._map(work, n)
        return Hits(hit, t, face, u, v)

    def gbuffer(self, origins, dirs, want: set[str] | None = None) -> dict:
        """Flat per-ray G-buffer arrays (N = number of rays); misses get 0 (or -1 for indices).

        Keys (only those in `want`; None = all of GBUFFER_KEYS):
          hit bool; t float32 (inf on a miss); face_id int32;
          position float64 (N,3) world, from barycentrics of the float64 vertices (not o + t d);
          geometric_normal float32 (N,3) unit face normal flipped to face the ray (dot(ng, dir) <= 0);
          normal float32 (N,3) interpolated vertex normal, normalized; where that is zero-length
            or NaN, the geometric normal. It is NOT flipped towards ng: at silhouettes it may face
            away from the eye (n.v < 0), which the shading models must handle (SHADING.md section 5);
          uv float32 (N,2) interpolated (zeros if the mesh has none);
          part int32 geometry.face_part[face]; material int32 geometry.face_material[face].
        """
        want = set(GBUFFER_KEYS) if want is None else set(want)
        unknown = want - set(GBUFFER_KEYS)
        if unknown:
            raise ValueError(f"visibility: unknown gbuffer keys {sorted(unknown)}; expected some of {list(GBUFFER_KEYS)}")
        o = self._local_origins(origins)
        n = len(o)
        d = self._dirs(dirs, n)
        has_uv = self.geometry.uv is not None
        want_n, want_ng = "normal" in want, "geometric_normal" in want
        want_uv = "uv" in want and has_uv
        # one float32 row table for the per-hit attributes wanted: [n0 e1 e2 | uv0 e1 e2]
        names = tuple(k for k, w in (("n", want_n), ("uv", want_uv)) if w)
        attr = self._table(names) if names else None
        col_uv = 9 if want_n else 0
        ngtab = self._table(("ng",)) if (want_n or want_ng) else None   # normals fall back to it
        risky = self._risky_normals() if want_n else None
        postab = self._table(("pos",), np.float64) if "position" in want else None
        labels = {k: self._labels(k) for k in ("part", "material") if k in want}
        computed = [k for k, w in (("position", postab is not None), ("geometric_normal", want_ng),
                                   ("normal", want_n), ("uv", want_uv)) if w]
        alloc = {"hit": ((n,), bool), "t": ((n,), np.float32), "face_id": ((n,), np.int32),
                 "position": ((n, 3), np.float64), "geometric_normal": ((n, 3), np.float32),
                 "normal": ((n, 3), np.float32), "uv": ((n, 2), np.float32),
                 "part": ((n,), np.int32), "material": ((n,), np.int32)}
        whole = None
        if self.threads == 1 and n:
            # one thread: cast every ray in one call and keep Embree's own primID / tfar arrays
            # as face_id / t (no copies); the attributes are still built chunk by chunk
            whole = self._scene.run(o, d, output=1)
            if "face_id" in want:
                alloc.pop("face_id")
                want_face = whole["primID"]
            if "t" in want:
                alloc.pop("t")
                want_t = whole["tfar"]
                want_t[whole["primID"] < 0] = np.float32(np.inf)
        out = {k: np.zeros(*alloc[k]) for k in want if k in alloc}
        if whole is not None:
            if "face_id" in want:
                out["face_id"] = want_face
            if "t" in want:
                out["t"] = want_t

        def work(a, b):
            if whole is None:
                r = self._scene.run(o[a:b], d[a:b], output=1)
            else:
                r = {"primID": whole["primID"][a:b], "u": whole["u"][a:b], "v": whole["v"][a:b]}
            f = r["primID"]                       # -1 on a miss
            h = f >= 0
            if "hit" in out:
                out["hit"][a:b] = h
            if whole is None and "face_id" in out:
                out["face_id"][a:b] = f
            if whole is None and "t" in out:
                out["t"][a:b] = np.where(h, r["tfar"], np.float32(np.inf))
            for k, lab in labels.items():
                out[k][a:b] = lab.take(f)         # index -1 gathers the appended -1
            if attr is None and postab is None and ngtab is None:
                return
            u, v = r["u"], r["v"]
            # Mostly-covered chunks: every ray, written straight into the output (a miss gathers
            # the tables' zero row, so its attributes come out 0). Otherwise: the hits only,
            # computed compactly and scattered (the outputs start zeroed).
            sel = None
            m = int(np.count_nonzero(h))
            if m == 0:
                return
            if m < _COMPACT_BELOW * (b - a):
                sel = np.flatnonzero(h)
                f, u, v = f[sel], u[sel], v[sel]

            def put(key, comps):                   # column by column: cheaper than row scatters
                dst = out[key][a:b]
                for j, x in enumerate(comps):
                    if sel is None:
                        dst[:, j] = x
                    else:
                        dst[:, j][sel] = x

            def facing_normals(rows):              # unit face normal, flipped to face the ray
                dd = d[a:b] if sel is None else d[a:b][sel]
                if rows is not None:
                    dd = dd[rows]
                gn = ngtab.take(f if rows is None else f[rows], axis=0)
                s = gn[:, 0] * dd[:, 0]
                s += gn[:, 1] * dd[:, 1]
                s += gn[:, 2] * dd[:, 2]
                gn *= np.where(s > 0, np.float32(-1), np.float32(1))[:, None]
                return gn

            ng = None
            if postab is not None:                # float64: p = v0 + u (v1 - v0) + v (v2 - v0)
                put("position", _interpolate(postab.take(f, axis=0), 0, 3, u, v))
            if want_ng:
                ng = facing_normals(None)
                put("geometric_normal", ng.T)
            if attr is not None:
                g = attr.take(f, axis=0)
                if want_n:                        # n = n0 + u (n1 - n0) + v (n2 - n0), normalized
                    nn = _interpolate(g, 0, 3, u, v, normalize=True)
                    if risky is not None:         # zero-length or NaN -> geometric normal
                        rows = np.flatnonzero(risky.take(f))
                        if len(rows):
                            ln2 = nn[0][rows] ** 2 + nn[1][rows] ** 2 + nn[2][rows] ** 2
                            rows = rows[~(np.abs(ln2 - np.float32(1)) < np.float32(1e-2))]
                            if len(rows):
                                fb = ng[rows] if ng is not None else facing_normals(rows)
                                for j in range(3):
                                    nn[j][rows] = fb[:, j]
                    put("normal", nn)
                if want_uv:                       # uv = uv0 + u (uv1 - uv0) + v (uv2 - uv0)
                    put("uv", _interpolate(g, col_uv, 2, u, v))

        self._map(work, n)
        return out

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
