"""Silhouette distances on public shape-retrieval data: bullseye and 1-NN, and their cost.

Run:  OPENBLAS_NUM_THREADS=1 python benchmarks/shapes.py [SHAPES_DIR]   (default ../shared/data/shapes,
      relative to the repository; the images are read from there, never copied into the project)

Data: Tari-1000 (Aslan & Tari, ICCV 2005): 1000 binary silhouettes, 50 classes × 20 articulated poses
(SHAPES_DIR/tari1000/obj<class>_<n>.png, foreground = 1). Protocol (SHAPES_DIR/README.md):
- bullseye: each shape queries all shapes (itself included); the same-class shapes among the
  2 × 20 = 40 nearest, divided by 20, averaged over the queries;
- 1-NN: leave-one-out nearest-neighbour accuracy.

Distances, side by side in one run, one thread:
- inner_distance: readkit.analyzers.shape_distance (what silhouette_distance computes now), one
  descriptor per mask, then descriptor_distance per pair;
- aligned_iou: the distance used before (readkit.analyzers.silhouette.aligned_iou_distance), one
  normalised mask per mask, then normalised_distance per pair;
- shape_context: OpenCV contrib's cv2.createShapeContextDistanceExtractor (defaults) on 100 points
  of the largest outer contour, centred and scaled to unit mean radius (it is not scale-invariant
  on raw pixels, ANALYZERS.md), computed once per unordered pair (it is asymmetric) as
  computeDistance(query with the lower index, other).
Shape context costs ~16 ms a pair, so all three are also scored on a deterministic subset where
shape context is affordable: every SUBSET_STEP-th class (classes 1, 1 + step, ...; all 20 shapes
of each), ranked within the subset (bullseye window 40 as on the full set). The full-set lines are
for the two fast distances.

Printed: `bullseye tari1000 <name> <percent>` (full set), `bullseye tari1000_subset <name> <percent>`,
`nn1 ...`, `ms_per_mask <name>`, `us_per_pair <name>` (wall time of the pair loop ÷ pairs, cached
descriptors), `ratio bullseye_vs_shape_context` (inner_distance ÷ shape_context on the subset),
`ratio time_vs_shape_context` (per-pair time), and the 1-minute load average at start and end.
"""
import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"

import re  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from readkit.analyzers import shape_distance as sd  # noqa: E402
from readkit.analyzers import silhouette as sil  # noqa: E402

SUBSET_STEP = int(os.environ.get("READKIT_SHAPES_SUBSET_STEP", "10"))
SC_POINTS = 100
cv2.setNumThreads(1)


def load(folder: Path):
    files = sorted(folder.glob("obj*_*.png"), key=lambda p: tuple(int(x) for x in re.findall(r"\d+", p.name)))
    if not files:
        raise SystemExit(f"{folder}: no obj<class>_<n>.png files")
    labels = np.array([int(re.findall(r"\d+", p.name)[0]) for p in files])
    masks = [cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) > 0 for p in files]
    return masks, labels


def scores(dmat: np.ndarray, labels: np.ndarray, class_size: int = 20) -> tuple[float, float]:
    """(bullseye %, 1-NN %) of a full distance matrix (ties broken by index, the query included)."""
    n = len(labels)
    order = np.argsort(dmat, axis=1, kind="stable")[:, :2 * class_size]
    bull = (labels[order] == labels[:, None]).sum(axis=1).mean() / class_size * 100
    loo = dmat + np.diag(np.full(n, np.inf))
    nn = (labels[loo.argmin(axis=1)] == labels).mean() * 100
    return float(bull), float(nn)


def matrix(items, dist, idx) -> tuple[np.ndarray, float]:
    """Symmetric distance matrix over items[idx] from dist on each unordered pair; seconds per pair."""
    n = len(idx)
    d = np.zeros((n, n))
    t0 = time.perf_counter()
    for a in range(n):
        ia = items[idx[a]]
        for b in range(a + 1, n):
            d[a, b] = d[b, a] = dist(ia, items[idx[b]])
    pairs = n * (n - 1) // 2
    return d, (time.perf_counter() - t0) / max(pairs, 1)


def sc_points(mask: np.ndarray) -> np.ndarray:
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    c = max(contours, key=cv2.contourArea).reshape(-1, 2).astype(np.float32)
    pick = np.linspace(0, len(c), SC_POINTS, endpoint=False).astype(int)
    p = c[pick]
    p -= p.mean(axis=0)
    p /= max(float(np.hypot(p[:, 0], p[:, 1]).mean()), 1e-6)
    return p.reshape(-1, 1, 2)


def timed(f, items):
    t0 = time.perf_counter()
    out = [f(x) for x in items]
    return out, (time.perf_counter() - t0) / len(items)


def main() -> None:
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "shared/data/shapes"
    load0 = os.getloadavg()
    print(f"started {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, load average "
          f"{load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, {os.cpu_count()} cores, one thread")
    masks, labels = load(root / "tari1000")
    classes = np.unique(labels)
    sub = np.flatnonzero(np.isin(labels, classes[::SUBSET_STEP]))
    print(f"tari1000: {len(masks)} shapes, {len(classes)} classes; subset: classes {[int(c) for c in classes[::SUBSET_STEP]]}, "
          f"{len(sub)} shapes")
    full = np.arange(len(masks))

    desc, ms_new = timed(sd.shape_descriptor, masks)
    norm, ms_old = timed(sil.normalise_silhouette, masks)
    scp, ms_sc = timed(sc_points, masks)
    extractor = cv2.createShapeContextDistanceExtractor()

    results = {}
    for name, items, dist, per_mask in (("inner_distance", desc, sd.descriptor_distance, ms_new),
                                        ("aligned_iou", norm, sil.normalised_distance, ms_old)):
        d_full, t_pair = matrix(items, dist, full)
        b, n = scores(d_full, labels)
        bs, ns = scores(d_full[np.ix_(sub, sub)], labels[sub])
        results[name] = dict(full=(b, n), subset=(bs, ns), us=t_pair * 1e6, ms=per_mask * 1e3)
    d_sc, t_sc = matrix(scp, lambda p, q: float(extractor.computeDistance(p, q)), sub)
    results["shape_context"] = dict(full=None, subset=scores(d_sc, labels[sub]), us=t_sc * 1e6, ms=ms_sc * 1e3)

    for name, r in results.items():
        if r["full"]:
            print(f"bullseye tari1000 {name} {r['full'][0]:.2f}")
    for name, r in results.items():
        print(f"bullseye tari1000_subset {name} {r['subset'][0]:.2f}")
    for name, r in results.items():
        if r["full"]:
            print(f"nn1 tari1000 {name} {r['full'][1]:.2f}")
        print(f"nn1 tari1000_subset {name} {r['subset'][1]:.2f}")
    for name, r in results.items():
        print(f"ms_per_mask {name} {r['ms']:.3f}")
    for name, r in results.items():
        print(f"us_per_pair {name} {r['us']:.1f}")
    print(f"ratio bullseye_vs_shape_context {results['inner_distance']['subset'][0] / results['shape_context']['subset'][0]:.3f}")
    print(f"ratio time_vs_shape_context {results['inner_distance']['us'] / results['shape_context']['us']:.4f}")
    load1 = os.getloadavg()
    print(f"ended {time.strftime('%H:%M UTC', time.gmtime())}, load average {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")


if __name__ == "__main__":
    main()
