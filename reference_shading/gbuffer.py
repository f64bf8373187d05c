"""G-buffer reading: the closest hits of a ray cast, read into per-hit attribute arrays.

Hit attributes use Embree's barycentrics: p = (1 - u - v) v0 + u v1 + v v2 for face (v0, v1, v2),
gathered from the per-face records and tables of reference_shading.face_tables into column-major
arrays, one row per hit, in ray order. Each cast's hits are read out of Embree's output while it is
still in cache (reference_shading.raycast hands the casts over in ray order). Where the optional
compiled kernel is built (reference_shading.kernel), it reads a cast's hits in one pass instead of
numpy's ~40, with the same bits.
"""
from __future__ import annotations

import cv2
import numpy as np

from . import kernel, parallel
from .face_tables import RECORD, FaceTables
from .raycast import CAST, RayCaster

GBUFFER_KEYS = ("hit", "t", "face_id", "position", "geometric_normal", "normal", "uv", "part", "material")
_READ = 1 << 15           # hits interpolated at a time: their temporaries (~40 bytes a hit) stay in the 2 MB L2,
                          # and numpy's fixed cost (~35 us a run of ~40 calls) stays small (16k: 1 % slower)
# per-hit arrays: key -> (components, 0 for a 1-D array; dtype)
_PER_HIT = {"t": (0, np.float32), "face_id": (0, np.int32), "position": (3, np.float64),
            "geometric_normal": (3, np.float32), "normal": (3, np.float32), "uv": (2, np.float32),
            "part": (0, np.int32), "material": (0, np.int32)}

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


def closest_hits(caster: RayCaster, tables: FaceTables, o, d, want) -> tuple[np.ndarray, np.ndarray, dict]:
    """hit (N,), index (M,) of the rays that hit, and the per-hit attributes in `want` (keys of
    GBUFFER_KEYS) of the rays (o, d) that `caster` casts and `tables` holds the faces of.

    Each cast's hits are read out of its output and interpolated _READ at a time while both are
    still in cache, into per-hit arrays sized for N hits (pages that are never written are never
    touched); casts are read in ray order (RayCaster.cast_in_order), so every hit's row is known.
    """
    n = len(o)
    interpolated = bool(want & {"position", "normal", "uv"})      # the barycentrics are read
    hit = np.empty(n, bool)
    index = np.empty(n, np.intp)
    out = {k: np.empty((n, c) if c else n, dt, order="F") for k, (c, dt) in _PER_HIT.items() if k in want}
    rest = {k: x for k, x in out.items() if k != "t"}     # the per-hit arrays read from the records
    size = min(n, CAST)                     # the most hits of one cast, and so of one run
    ramp = _ramp(size)
    compiled = _compiled_reader(tables, rest, out.get("t"), d, hit, index)
    if rest and not compiled:                # per-run temporaries, reused (one thread reads at a time)
        fill = _attribute_filler(tables, rest, d, index, size)
        face_all, u_all, v_all = np.empty(size, np.int32), np.empty(size, np.float32), np.empty(size, np.float32)
    m = 0                                    # rows read so far

    def mask(a, r) -> None:                  # which rays of the cast at ray a hit (on the casting thread)
        np.greater_equal(r["primID"], 0, out=hit[a:a + len(r["primID"])])

    def read_cast(a, r) -> None:             # its hits -> rows m, m + 1, ..., ~_READ at a time
        nonlocal m
        if compiled:                         # the hit mask too, in the same pass
            m += compiled(a, r, m)
            return
        h = hit[a:a + len(r["primID"])]      # the cast's mask, as mask() wrote it
        hits = ramp[:len(h)][h]              # the cast's rays that hit: one scan of its mask, then takes
        for s, e in parallel.nearest_spans(len(hits), _READ):
            read(r, hits[s:e], a, m + s)
        m += len(hits)

    def read(r, i, a, at) -> None:           # hits on rays a + i (i within the cast at ray a) -> rows at, ...
        count = len(i)                       # (take's "wrap" mode only skips the bounds check: i is in range)
        np.add(i, a, out=index[at:at + count])
        if "t" in out:
            r["tfar"].take(i, out=out["t"][at:at + count], mode="wrap")
        if rest:
            face = r["primID"].take(i, out=face_all[:count], mode="wrap")     # the caster's face order
            u = r["u"].take(i, out=u_all[:count], mode="wrap") if interpolated else None
            v = r["v"].take(i, out=v_all[:count], mode="wrap") if interpolated else None
            fill(at, face, u, v)

    caster.cast_in_order(o, d, read_cast, on_cast=None if compiled else mask)
    return hit, index[:m], {k: x[:m] for k, x in out.items()}


def _layout(tables: FaceTables, out):
    """How the per-hit arrays `out` (keys of _PER_HIT other than t) are read: no_uv (uv wanted
    from a mesh without uv: zeros), the per-face record (stride, columns, packed: see
    FaceTables.record), risky (FaceTables.risky_normals, when the normal is wanted) and the labels
    read by a take of their own (not packed with the face id)."""
    no_uv = "uv" in out and tables.geometry.uv is None
    keys = [k for k in out if k in RECORD and not (k == "uv" and no_uv)]
    stride, columns, packed = tables.record(keys) if set(keys) - {"face_id"} else (0, {}, None)
    risky = tables.risky_normals() if "normal" in out else None
    labels = [k for k in ("part", "material", "face_id") if k in out and not (packed and k in (packed[0], "face_id"))]
    return no_uv, stride, columns, packed, risky, labels


def _compiled_reader(tables: FaceTables, out, t, d, hit, index):
    """read(a, r, at) -> hits: the cast of rays a, a + 1, ... (Embree's output r) read by the
    compiled kernel (reference_shading.kernel) into hit, index, t and the per-hit arrays `out`
    from row `at` on; the same bits as the numpy path. None when the kernel is not built."""
    if kernel.LIB is None or np.dtype(np.intp).itemsize != 8:
        return None
    no_uv, stride, columns, packed, risky, labels = _layout(tables, out)
    cols = {k: [x[:, j] for j in range(x.shape[1])] if x.ndim == 2 else [x] for k, x in out.items()}
    ops = []
    if packed:
        ops.append(kernel.op(kernel.PACKED, columns[packed[0]][0], stride, dst=(out[packed[0]], out["face_id"]),
                             bits=packed[1]))
    for k in labels:
        src, fs = (columns[k][0], stride) if k in columns else (tables.face_of, 1)
        ops.append(kernel.op(kernel.LABEL, src, fs, dst=cols[k]))
    if "position" in out:
        pos = tables.table("pos", np.float64)
        ops.append(kernel.op(kernel.POSITION, pos, 1, pos.shape[1], cols["position"]))
    ng = (columns["geometric_normal"][0], stride, 1) if "geometric_normal" in columns else None
    if ng:
        ops.append(kernel.op(kernel.FACING, *ng, dst=cols["geometric_normal"]))
    if "normal" in out:
        if risky is not None and ng is None:
            ng = (tables.table("ng"), 1, len(tables.faces))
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


def _attribute_filler(tables: FaceTables, out, d, index, size: int):
    """fill(at, face, u, v): rows at .. at + M of the per-hit arrays `out` (a subset of
    _PER_HIT's keys other than t, each sized for every hit) for hits on faces `face` (M,) int32
    (the tables' face order, M <= size) at barycentrics u, v (None when no interpolated attribute
    is wanted); d the (N,3) ray directions, index the rays that hit, by row. What does not
    change from run to run (record, column views, scratch) is set up here, once a call."""
    no_uv, stride, columns, packed, risky, labels = _layout(tables, out)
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
                tables.face_of.take(face, out=out[k][at:e], mode="wrap")
        if "position" in out:             # float64: p = v0 + u (v1 - v0) + v (v2 - v0)
            _interpolate(tables.table("pos", np.float64), f, u.astype(np.float64), v.astype(np.float64),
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
                            facing_normal(tables.table("ng"), f[rows], index[at:e][rows],
                                          [np.empty(len(rows), np.float32) for _ in range(3)])
                        for j in range(3):
                            nn[j][rows] = fb[j]
        if "uv" in out:                   # uv = uv0 + u (uv1 - uv0) + v (uv2 - uv0); zeros without uv
            if no_uv:
                out["uv"][at:e] = 0
            else:
                _interpolate(columns["uv"], fr, u, v, [x[at:e] for x in col["uv"]], tmp=y_all[:m])

    return fill
