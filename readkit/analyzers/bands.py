"""Body regions of one figure, and the small frame helpers the value / chest / hue / rim analyzers share.

Regions (ANALYZERS.md §3-4): feet, legs, waist, chest, head. From the part labels when the frame has
them (``Frame.roles`` maps a role to label names; a role absent from ``roles`` means the label of that
name), otherwise from height fractions of the mask's bounding box, measured from its bottom row (the
feet; row 0 of the image is the top):

    feet 0-12 %, legs 12-45 %, waist 45-55 %, chest 55-80 %, head 80-100 %

A pixel row r of a box spanning rows top..bottom has height fraction f = (bottom + 0.5 - r) / (bottom -
top + 1) (its centre); it belongs to the band with lo <= f < hi (the head also takes f = 1).
Every function here returns which method was used so a finding can say so.
"""
from __future__ import annotations

import math
import warnings
import weakref
from dataclasses import dataclass, field

import numpy as np

from readkit.analyzers.base import Frame
from readkit.analyzers.evidence import Table
from readkit.colour import SPACES, chroma, space_key, to_perceptual, to_perceptual_few

BAND_ORDER = ("feet", "legs", "waist", "chest", "head")
HEIGHT_FRACTIONS = {"feet": (0.0, 0.12), "legs": (0.12, 0.45), "waist": (0.45, 0.55),
                    "chest": (0.55, 0.80), "head": (0.80, 1.0)}


@dataclass
class Bands:
    """Boolean (H,W) masks per band, all inside the figure mask.

    method: "labels" (from part labels via Frame.roles) or "height" (height fractions of the mask).
    note: why height bands were used although labels exist ("" otherwise).
    weapon: the weapon role's mask (labels only), else None. chest includes it when asked.
    """

    masks: dict[str, np.ndarray]
    method: str
    note: str = ""
    weapon: np.ndarray | None = None
    counts: dict[str, int] = field(default_factory=dict)


def figure_mask(frame: Frame) -> np.ndarray:
    """Covered pixels (alpha >= 0.5) whose colour is finite (NaN/inf pixels are dropped)."""
    rgb = np.asarray(frame.rgb)
    if rgb.dtype not in (np.float32, np.float64):
        rgb = np.asarray(rgb, float)
    alpha = np.asarray(frame.alpha, float)          # NaN alpha compares False: not covered
    if rgb.ndim != 3 or rgb.shape[-1] != 3 or rgb.shape[:2] != alpha.shape:
        raise ValueError(f"frame rgb {rgb.shape} / alpha {alpha.shape}: expected (H,W,3) and (H,W)")
    return finite_rows(rgb) & (alpha >= 0.5)


def finite_rows(a: np.ndarray) -> np.ndarray:
    """(...) bool: all three channels of a (...,3) array finite. Channel by channel: np.all(axis=-1)
    over a length-3 last axis is ~10x slower on a frame."""
    return np.isfinite(a[..., 0]) & np.isfinite(a[..., 1]) & np.isfinite(a[..., 2])


def take_rows(a: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """a[idx] for an (N,k) array and integer indices: the same rows, gathered ~5x faster than fancy
    indexing of a 2-D array (np.take along axis 0)."""
    return np.take(a, idx, axis=0)


def _row_view(a: np.ndarray) -> np.ndarray:
    """(N,) view of a C-contiguous (N,k) array, one opaque item per row (row copies become memcpy)."""
    return a.view(np.dtype((np.void, a.shape[1] * a.itemsize))).reshape(-1)


def put_rows(out: np.ndarray, idx: np.ndarray, values: np.ndarray) -> None:
    """out[idx] = values for a C-contiguous (N,k) array `out` (rows written as whole items, ~8x faster
    than fancy assignment into a 2-D array)."""
    if not out.flags.c_contiguous:
        out[idx] = values
        return
    values = np.ascontiguousarray(values, dtype=out.dtype).reshape(-1, out.shape[1])
    _row_view(out)[idx] = _row_view(values)


def height_fraction_rows(mask: np.ndarray) -> np.ndarray | None:
    """(H,) height fraction of each row's centre from the bottom of the mask's bounding box (0 feet,
    1 top of the head); rows outside the box get values outside [0,1]. None for an empty mask."""
    rows = np.flatnonzero(np.any(mask, axis=1))
    if rows.size == 0:
        return None
    top, bottom = rows[0], rows[-1]
    r = np.arange(mask.shape[0], dtype=float)
    return (bottom + 0.5 - r) / float(bottom - top + 1)


def band_spans(frac: np.ndarray | None, masks: dict[str, np.ndarray]) -> tuple:
    """(start, end, band) along the height fraction, feet to head, for marking a height profile:
    each band's median row height, the spans meeting halfway between neighbouring medians (labelled
    bands overlap in height — arms beside the chest — so a span is where a band dominates, not all of
    its pixels); bands without pixels are left out. () when `frac` is None."""
    if frac is None:
        return ()
    med = []
    for name in BAND_ORDER:
        rows = np.flatnonzero(np.asarray(masks[name]).any(axis=1)) if name in masks else np.array([], int)
        if rows.size:
            weights = np.asarray(masks[name])[rows].sum(axis=1)
            med.append((float(np.median(np.repeat(frac[rows], weights))), name))
    med.sort()
    cuts = [0.0] + [(a + b) / 2 for (a, _), (b, _) in zip(med[:-1], med[1:])] + [1.0]
    return tuple((round(cuts[i], 4), round(cuts[i + 1], 4), name) for i, (_, name) in enumerate(med))


def height_bands(mask: np.ndarray) -> dict[str, np.ndarray]:
    """Band masks from height fractions (HEIGHT_FRACTIONS) of the mask's bounding box."""
    f = height_fraction_rows(mask)
    out = {}
    for name in BAND_ORDER:
        lo, hi = HEIGHT_FRACTIONS[name]
        if f is None:
            out[name] = np.zeros_like(mask, dtype=bool)
            continue
        rows = (f >= lo) & ((f < hi) | ((name == "head") & (f <= hi)))
        out[name] = mask & rows[:, None]
    return out


def body_bands(frame: Frame, chest_includes_weapon: bool = False) -> Bands:
    """Band masks of the figure, from labels when they give at least feet and chest pixels, else heights."""
    mask = figure_mask(frame)
    note = ""
    if frame.labels is not None:
        labels = np.asarray(frame.labels)
        if labels.shape != mask.shape:
            raise ValueError(f"frame labels {labels.shape}: expected the image shape {mask.shape}")
        masks = {name: frame.role_mask(name) & mask for name in BAND_ORDER}
        weapon = frame.role_mask("weapon") & mask
        if masks["feet"].any() and masks["chest"].any():
            if chest_includes_weapon:
                masks["chest"] = masks["chest"] | weapon
            return Bands(masks, "labels", "", weapon if weapon.any() else None, _counts(masks))
        note = "labels present but no feet and chest labels; used height bands"
    masks = height_bands(mask)
    return Bands(masks, "height", note, None, _counts(masks))


def _counts(masks):
    return {k: int(v.sum()) for k, v in masks.items()}


def band_table(title: str, stats: dict[str, dict], columns: dict[str, str], digits: int) -> Table:
    """evidence.Table of per-band numbers, feet to head: each band's pixel count ("n") and its
    stats[band][key] for each key -> heading of `columns`, to `digits` decimals ("–" when missing)."""
    def num(v):
        return "–" if v is None else f"{v:.{digits}f}"
    return Table(title, ("region", "pixels", *columns.values()),
                 tuple((name, str(stats[name]["n"]), *(num(stats[name][k]) for k in columns)) for name in BAND_ORDER))


def perceptual_on_mask(rgb: np.ndarray, mask: np.ndarray, space: str) -> np.ndarray:
    """(H,W,3) perceptual colour (readkit.colour.to_perceptual) on mask pixels only, 0 elsewhere.

    Converting only the pixels read keeps the cost to the figure (ANALYZERS.md: ~1 µs/pixel); the
    conversion goes through `perceptual_pixels`, so analyzers reading the same frame share it."""
    mask = np.asarray(mask, bool)
    out = np.zeros(mask.shape + (3,))
    if mask.any():
        put_rows(out.reshape(-1, 3), np.flatnonzero(mask), perceptual_pixels(rgb, mask, space))
    return out


class _Converted:
    """Perceptual colours already computed for one rgb array (see `perceptual_pixels`)."""

    __slots__ = ("ref", "shape", "spaces")

    def __init__(self, ref, shape):
        self.ref = ref
        self.shape = shape
        # space -> (done (H*W,) bool, colours (H*W,3), the linear RGB they were computed from (H*W,3))
        self.spaces = {}


_CONVERTED: dict[int, _Converted] = {}             # id(rgb object) -> _Converted, while the object lives


def _converted_for(rgb, shape) -> _Converted | None:
    """The cache entry of the array object `rgb` (created when missing); None when `rgb` cannot be
    weakly referenced (a list, a scalar): then nothing is cached."""
    import weakref

    key = id(rgb)
    entry = _CONVERTED.get(key)
    if entry is not None and entry.ref() is rgb and entry.shape == shape:
        return entry
    try:
        ref = weakref.ref(rgb, lambda _r, key=key: _CONVERTED.pop(key, None))
    except TypeError:
        return None
    entry = _Converted(ref, shape)
    _CONVERTED[key] = entry
    return entry


def perceptual_pixels(rgb, mask: np.ndarray, space: str, few_colours: bool = False) -> np.ndarray:
    """(N,3) to_perceptual(rgb[mask], space) for an (H,W,3) linear RGB array and an (H,W) bool mask.

    The same values as converting rgb[mask] directly (the conversion is per pixel), but each pixel of
    one rgb array object is converted once per colour space: value, chest, rim, team and shadow-hue
    analyzers all read the figure pixels of the same frames (so only the pixels read are converted,
    and once). The cache lives as long as the array object (weak reference) and is checked against the
    array's current values on the pixels returned, so an array edited in place is converted again.
    few_colours: the array holds few distinct colours (the albedo AOV's paint, a flat screenshot):
    each distinct colour is converted once (readkit.colour.to_perceptual_few; the same values).
    """
    if space not in SPACES:
        raise ValueError(f"colour space {space!r}: expected one of {', '.join(SPACES)}")
    arr = np.asarray(rgb, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    if arr.ndim != 3 or arr.shape[-1] != 3 or mask.shape != arr.shape[:2]:
        return to_perceptual(arr[mask], space)
    entry = _converted_for(rgb, arr.shape)
    if entry is None:
        return to_perceptual(arr[mask], space)
    idx = np.flatnonzero(mask)
    flat = arr.reshape(-1, 3)
    key = space_key(space)                          # the name and its viewing conditions
    if key not in entry.spaces:
        entry.spaces[key] = (np.zeros(mask.size, bool), np.zeros((mask.size, 3)), np.zeros((mask.size, 3)))
    done, jab, snap = entry.spaces[key]
    have = done[idx]
    if have.any():
        old = idx[have]
        s, f = take_rows(snap, old).reshape(-1), take_rows(flat, old).reshape(-1)
        eq = s == f
        if not eq.all():
            eq |= np.isnan(s) & np.isnan(f)         # NaN == NaN: unchanged
            if not eq.all():                        # edited in place since: forget those pixels
                e3 = eq.reshape(-1, 3)
                same = e3[:, 0] & e3[:, 1] & e3[:, 2]
                done[old[~same]] = False
                have = done[idx]
    todo = idx[~have]
    if todo.size:
        px = take_rows(flat, todo)
        put_rows(jab, todo, (to_perceptual_few if few_colours else to_perceptual)(px, space))
        put_rows(snap, todo, px)
        done[todo] = True
    return take_rows(jab, idx)


def perceptual_image(rgb, space: str) -> np.ndarray:
    """to_perceptual(rgb, space) of a whole (H,W,3) image through `perceptual_pixels`' cache: an
    environment screenshot read by the three environment checks, in the audit and again in its
    coarse run (the same loaded array), is converted once. Other shapes: to_perceptual."""
    arr = np.asarray(rgb)
    if arr.ndim != 3 or arr.shape[-1] != 3:
        return to_perceptual(rgb, space)
    # a screenshot's flat areas repeat colours exactly: each distinct one converted once
    return perceptual_pixels(rgb, np.ones(arr.shape[:2], bool), space, few_colours=True).reshape(arr.shape[:2] + (3,))


def half_resolution(frame: Frame) -> Frame | None:
    """The frame at half resolution (2x2 box mean of colour, alpha and float AOVs; nearest for labels).

    Used for the cheap accuracy estimate "change at half resolution" (the audit's coarse run,
    readkit.audit.accuracy, adds its own).
    None when the frame is smaller than 2x2. The chest, shadow-hue and rim analyzers all halve the
    same frames: the half frame is kept while `frame` lives and handed out again as long as the frame's
    fields are the same objects with the same values, so its colours are converted once
    (`perceptual_pixels`) for all of them. Treat the result as read-only."""
    h, w = np.asarray(frame.alpha).shape
    if h < 2 or w < 2:
        return None
    key = id(frame)
    hit = _HALVES.get(key)
    if hit is not None and hit[0]() is frame and _same_fields(frame, hit[1]):
        return hit[2]
    half = _halve(frame, h // 2 * 2, w // 2 * 2)
    fields = _fields_snapshot(frame)
    if fields is not None:
        try:
            ref = weakref.ref(frame, lambda _r, key=key: _HALVES.pop(key, None))
        except TypeError:
            return half
        _HALVES[key] = (ref, fields, half)
    return half


def _box(a, h2: int, w2: int) -> np.ndarray:
    """2x2 box mean (float; NaN as 0, +-inf as +-max float, as np.nan_to_num) or the top-left pixel
    of each block (integer and bool arrays) of a[:h2, :w2]."""
    a = np.asarray(a)[:h2, :w2]
    if a.dtype.kind in "iub":
        return a[::2, ::2]
    a = a.astype(float)
    if not np.isfinite(a).all():
        a = np.nan_to_num(a, nan=0.0)
    return 0.25 * (a[0::2, 0::2] + a[1::2, 0::2] + a[0::2, 1::2] + a[1::2, 1::2])


def _halve(frame: Frame, h2: int, w2: int) -> Frame:
    return Frame(rgb=_box(frame.rgb, h2, w2), alpha=_box(frame.alpha, h2, w2),
                 labels=None if frame.labels is None else _box(frame.labels, h2, w2),
                 label_names=list(frame.label_names), roles=dict(frame.roles),
                 aovs={k: _box(v, h2, w2) for k, v in frame.aovs.items()}, source=frame.source,
                 key_light=frame.key_light)


# id(frame) -> (weak reference to the frame, snapshot of its fields, its half_resolution Frame)
_HALVES: dict[int, tuple] = {}


def _frame_arrays(frame: Frame) -> list:
    return [frame.rgb, frame.alpha, frame.labels, *frame.aovs.values()]


def _fields_snapshot(frame: Frame):
    """What half_resolution read: the array objects (identity), copies of their values, and the plain
    fields; None when an array field is not an ndarray (nothing is cached then)."""
    arrays = _frame_arrays(frame)
    if not all(a is None or isinstance(a, np.ndarray) for a in arrays):
        return None
    return (arrays, [None if a is None else a.copy() for a in arrays], list(frame.aovs),
            list(frame.label_names), {k: list(v) for k, v in frame.roles.items()}, frame.source, frame.key_light)


def _same_values(a: np.ndarray, b: np.ndarray) -> bool:
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if np.array_equal(a, b):
        return True
    return a.dtype.kind in "fc" and np.array_equal(a, b, equal_nan=True)


def _same_fields(frame: Frame, snap) -> bool:
    arrays, copies, aov_names, label_names, roles, source, key_light = snap
    now = _frame_arrays(frame)
    if len(now) != len(arrays) or any(x is not y for x, y in zip(now, arrays)):
        return False
    if (list(frame.aovs) != aov_names or list(frame.label_names) != label_names or frame.source != source
            or frame.key_light != key_light or {k: list(v) for k, v in frame.roles.items()} != roles):
        return False
    return all(a is None or _same_values(a, c) for a, c in zip(now, copies))


def clean(obj):
    """A JSON-able copy of `obj`: numpy scalars/arrays to Python, non-finite floats to None."""
    t = type(obj)                                  # the common exact types first (same results)
    if t is float:
        return obj if math.isfinite(obj) else None
    if t is str or t is int or t is bool or obj is None:
        return obj
    if t is dict:
        return {str(k): clean(v) for k, v in obj.items()}
    if t is list:
        return [clean(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return clean(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    return obj


def finite_or_none(x) -> float | None:
    """float(x) when finite, else None."""
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if np.isfinite(x) else None


def albedo_regions(jab, mask, labels=None) -> np.ndarray:
    """(H,W) int region id of similar albedo per mask pixel (-1 outside): the part labels when given,
    else k-means (k ≤ 3, fixed seed) on the a'b' of the brighter chromatic pixels, centres closer
    than 8 a'b' units merged (one paint split by its shading), every pixel given its nearest seed's
    region (readkit.analyzers.shadow_hue's module doc)."""
    region = np.full(mask.shape, -1, int)
    if labels is not None:
        region[mask] = np.asarray(labels)[mask]
        return region
    from scipy.cluster.vq import kmeans2            # (scipy.cluster: only for unlabelled frames)
    from scipy.ndimage import distance_transform_edt
    J, C = jab[..., 0], chroma(jab)
    ref = mask & (C >= 2.0)
    if ref.sum() >= 2:
        ref &= J >= np.median(J[ref])
    if ref.sum() < 6:
        region[mask] = 0
        return region
    ab = jab[ref][:, 1:]
    if np.hypot(*np.ptp(ab, axis=0)) < 8.0:
        # every centre would lie within 8 of every other and be merged below: one region (and no
        # k-means on identical points, which divides by zero in its ++ initialisation)
        region[mask] = 0
        return region
    k = int(min(3, ref.sum() // 2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")          # "one of the clusters is empty": merged below anyway
        centres, lab = kmeans2(ab, k, seed=0, minit="++", iter=20)
    # merge centres closer than 8 (a'b' units): one albedo split by shading variation
    root = list(range(k))
    for i in range(k):
        for j in range(i):
            if np.hypot(*(centres[i] - centres[j])) < 8.0:
                root[i] = root[j]
                break
    lab = np.asarray(root)[lab]
    seed = np.full(mask.shape, -1, int)
    seed[ref] = lab
    _, (ri, ci) = distance_transform_edt(seed < 0, return_indices=True)
    region[mask] = seed[ri, ci][mask]
    return region


FLAT_SPREAD = 1.8     # J' (2 ×0.907 with the viewing conditions): less lightness variation than this is no shading


def shading_spread(frame: Frame, space) -> float:
    """How much lightness varies inside one paint: the largest 20-80 % quantile spread of J' within an
    albedo region (albedo_regions) of the figure; ~0 for flat-colour art or an unlit render."""
    mask = figure_mask(frame)
    if not mask.any():
        return 0.0
    jab = perceptual_on_mask(frame.rgb, mask, space)
    region = albedo_regions(jab, mask, frame.labels)
    spread = 0.0
    for r in np.unique(region[mask]):
        j = jab[..., 0][mask & (region == r)]
        if j.size >= 4:
            lo, hi = np.quantile(j, [0.2, 0.8])
            spread = max(spread, float(hi - lo))
    return spread
