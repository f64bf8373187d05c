"""Team separation: friend or foe at a glance, carried by colour (RED warm, BLU cool).

ANALYZERS.md §1 and "Perceptual colour, done right". For each class and view, the frames of the two
teams (Inputs.teams[0], the warm team, and Inputs.teams[1], the cool one) show the same pose under
the same lights, so their pixels line up:

- per-pixel ΔE on the aligned pixels (covered and finite in both frames);
- the **team-coloured region**: the pixels whose labels have the role "team" when both frames have
  labels and that role, otherwise the aligned pixels whose per-pixel ΔE exceeds REGION_FLOOR (the
  pixels the team materials change); the whole character when no pixel does;
- the **team-mean colours**: the mean *linear* RGB of that region per team (what the eye integrates
  at a distance), converted to the UCS space (CAM16-UCS by default); their Euclidean ΔE — a UCS
  distance, not CIEDE2000, which compresses large differences;
- the chroma-weighted circular mean hue of each team's region pixels, the hue gap, and their
  readkit.colour.warmth (+1 warm pole, −1 cool pole);
- the same ΔE of the means after Machado 2009 CVD simulation (protan, deutan, tritan at severity 1.0
  and 0.6, in linear RGB), in grayscale (|ΔJ'| of the luminance-only colours) and at thumbnail size
  (Inputs.thumbnails when given, else a 4x area downsample of the frames).

Findings, all with check "team_separation", subject = class, view = view, team =
``"<warm>|<cool>"`` (e.g. "red|blu"): the team-mean ΔE in normal vision (threshold "delta_e");
``"<warm>|<cool>:cvd"``: the worst ΔE over the six CVD simulations ("delta_e_cvd"); and
``"<warm>|<cool>:warm_cool"``: warmth(warm team) − warmth(cool team) ("warm_cool"; below 0, i.e. RED
not warmer than BLU, fails). Roster (subject "roster", team "<warm>|<cool>", view None): the smallest
team-mean ΔE between the warm team of one class and the cool team of *another* class, same view.
"""
from __future__ import annotations

import warnings

import numpy as np

from reference_shading.colour import linear_to_srgb8
from reference_shading.plan import Needs
from readkit.analyzers.base import (Analyzer, Frame, Grading, Inputs, Measurement, Metric, Threshold, incomplete,
                                   measure)
from readkit.analyzers.bands import finite_rows, perceptual_pixels, take_rows
from readkit.analyzers.evidence import ImageGrid, Matrix, Picture, PlotSeries
from readkit.analyzers.team_previews import preview_evidence
from readkit.colour import (CVD_KINDS, SPACE_LABEL, circular_mean_hue, delta_e, grayscale, hue_difference,
                            simulate_cvd, to_perceptual, warmth)

CHECK = "team_separation"
REGION_FLOOR = 3.0                       # ΔE (in the analysis space): a pixel the team materials change
CVD_SEVERITIES = (1.0, 0.6)              # full, and partial (anomalous trichromacy is the common case)
CVD_VARIANTS = tuple(f"{k}_{s:.1f}" for k in CVD_KINDS for s in CVD_SEVERITIES)
THUMBNAIL_FACTOR = 4                     # area downsample when no thumbnails are given

METRICS = {
    "delta_e": Metric("ΔE", Threshold(good=16.0, poor=8.0), "team-mean ΔE, normal vision"),
    "delta_e_cvd": Metric("ΔE", Threshold(good=8.0, poor=4.0), "worst team-mean ΔE over the CVD simulations"),
    "warm_cool": Metric("warmth difference", Threshold(good=0.5, poor=0.0),
                        "warmth(warm team) − warmth(cool team), in [−2, 2]"),
}
THRESHOLDS = {k: m.threshold for k, m in METRICS.items()}


# --------------------------------------------------------------------------------------------------
# pixel helpers
# --------------------------------------------------------------------------------------------------

def valid_pixels(frame: Frame) -> np.ndarray:
    """(H,W) bool: covered (alpha >= 0.5) and all three channels finite."""
    rgb = np.asarray(frame.rgb, dtype=np.float64)
    alpha = np.asarray(frame.alpha, dtype=np.float64)
    if rgb.ndim != 3 or rgb.shape[-1] != 3 or alpha.shape != rgb.shape[:2]:
        raise ValueError(f"frame: expected rgb (H,W,3) and alpha (H,W), got {rgb.shape} and {alpha.shape}")
    with np.errstate(invalid="ignore"):
        return (alpha >= 0.5) & finite_rows(rgb)


def downsample_frame(frame: Frame, factor: int) -> Frame:
    """Area (box) downsample by an integer factor, alpha-weighted; NaN pixels count as transparent.

    rgb_out = Σ(α·rgb) / Σα over each factor×factor block, α_out = Σα / factor². Labels are dropped
    (no meaningful average). A frame smaller than one block is returned unchanged.
    """
    rgb = np.asarray(frame.rgb, dtype=np.float64)
    alpha = np.asarray(frame.alpha, dtype=np.float64)
    h, w = (rgb.shape[0] // factor) * factor, (rgb.shape[1] // factor) * factor
    if factor <= 1 or h == 0 or w == 0:
        return frame
    rgb, alpha = rgb[:h, :w], alpha[:h, :w]
    ok = finite_rows(rgb) & np.isfinite(alpha)
    a = np.where(ok, np.clip(np.nan_to_num(alpha), 0.0, 1.0), 0.0)
    # per channel (a length-3 broadcast is ~10x slower), into the same (h, w, 3) layout for the sums
    rgb0 = np.nan_to_num(rgb)
    pm = np.empty((h, w, 3))
    for c in range(3):
        pm[..., c] = np.where(ok, rgb0[..., c] * a, 0.0)
    a_sum = a.reshape(h // factor, factor, w // factor, factor).sum(axis=(1, 3))
    pm_sum = pm.reshape(h // factor, factor, w // factor, factor, 3).sum(axis=(1, 3))
    pos, den = a_sum > 0, np.maximum(a_sum, 1e-12)
    out_rgb = np.empty(pm_sum.shape)
    for c in range(3):
        out_rgb[..., c] = np.where(pos, pm_sum[..., c] / den, 0.0)
    return Frame(rgb=out_rgb, alpha=a_sum / factor ** 2, source=frame.source)


def team_region(fa: Frame, fb: Frame, space: str) -> dict:
    """Aligned pixels, their per-pixel ΔE, and the team-coloured region of two same-pose frames.

    Returns {"aligned": (H,W) bool or None when shapes differ, "de": per-pixel ΔE of aligned pixels,
    "region_a"/"region_b": (H,W) bool, "source": how the region was chosen, "jab_a"/"jab_b": perceptual
    colours of each team's region pixels}. Only the pixels read are converted (to_perceptual).
    """
    va, vb = valid_pixels(fa), valid_pixels(fb)
    roles = (fa.labels is not None and fb.labels is not None and "team" in fa.roles and "team" in fb.roles)
    if va.shape != vb.shape:
        # not the same framing: no per-pixel comparison; each team's region is its own
        ra = (fa.role_mask("team") & va) if roles else va
        rb = (fb.role_mask("team") & vb) if roles else vb
        src = "labels with role 'team' (frames not aligned)" if roles else "whole character (frames not aligned)"
        return {"aligned": None, "de": np.zeros(0), "region_a": ra, "region_b": rb, "source": src,
                "jab_a": perceptual_pixels(fa.rgb, ra, space), "jab_b": perceptual_pixels(fb.rgb, rb, space)}
    aligned = va & vb
    # each frame's covered pixels converted once (one call), shared with the other analyzers, which
    # read the same pixels (bands.figure_mask == valid_pixels); the aligned ones are a subset of them
    jab_a = np.compress(aligned[va], perceptual_pixels(fa.rgb, va, space), axis=0)
    jab_b = np.compress(aligned[vb], perceptual_pixels(fb.rgb, vb, space), axis=0)
    de = delta_e(jab_a, jab_b)
    if roles:
        sel = (fa.role_mask("team") & fb.role_mask("team"))[aligned]
        src = "labels with role 'team'"
    else:
        sel = de > REGION_FLOOR
        src = f"pixels whose ΔE between the teams exceeds {REGION_FLOOR:g}"
    if not np.any(sel):
        sel = np.ones(de.shape, bool)
        src = "whole character (no pixel differs between the teams)" if not roles else \
            "whole character (no pixel has the role 'team')"
    region = np.zeros(aligned.shape, bool)
    region[aligned] = sel
    return {"aligned": aligned, "de": de, "region_a": region, "region_b": region, "source": src,
            "jab_a": np.compress(sel, jab_a, axis=0), "jab_b": np.compress(sel, jab_b, axis=0)}


def mean_linear(frame: Frame, region: np.ndarray) -> np.ndarray:
    """Mean linear RGB (3,) of the region's pixels (NaN-free: region pixels are finite)."""
    rgb = np.asarray(frame.rgb, float)
    region = np.asarray(region, bool)
    if rgb.ndim != 3 or rgb.shape[:2] != region.shape:
        px = rgb[region]
    else:                                    # the same (N, 3) rows as rgb[region], gathered faster
        px = take_rows(rgb.reshape(-1, 3), np.flatnonzero(region))
    return px.mean(axis=0) if px.size else np.full(3, np.nan)


def _cvd(rgb, kind: str, severity: float) -> np.ndarray:
    """simulate_cvd without colour-science's note that Machado's tritan matrices are an approximation."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Machado.*")
        return simulate_cvd(rgb, kind, severity)


_CVD_PAIRS: dict = {}


def cvd_pairs(mean_a, mean_b) -> list[tuple[np.ndarray, np.ndarray]]:
    """[(_cvd(mean_a, k, s), _cvd(mean_b, k, s)) for each CVD_VARIANTS k, s], both colours simulated
    in one call per variant (the simulation is per colour, so the same values). Kept for the last few
    pairs: compare_means and _swatches simulate the same team means."""
    a, b = np.asarray(mean_a, float), np.asarray(mean_b, float)
    if a.shape != (3,) or b.shape != (3,):
        return [(_cvd(mean_a, k, s), _cvd(mean_b, k, s)) for k in CVD_KINDS for s in CVD_SEVERITIES]
    key = (a.tobytes(), b.tobytes())
    hit = _CVD_PAIRS.get(key)
    if hit is None:
        both = np.stack([a, b])
        hit = [tuple(_cvd(both, k, s)) for k in CVD_KINDS for s in CVD_SEVERITIES]
        if len(_CVD_PAIRS) >= 8:
            _CVD_PAIRS.pop(next(iter(_CVD_PAIRS)))      # the oldest pair
        _CVD_PAIRS[key] = hit
    return [(x.copy(), y.copy()) for x, y in hit]


def compare_means(mean_a, mean_b, space: str) -> dict:
    """ΔE of two mean linear colours in normal vision, under each CVD simulation, and in grayscale."""
    # every variant of both colours in one conversion (per colour, so the same values as one call each):
    # rows 2i, 2i+1 = variant i of mean_a, mean_b; variants: normal, each CVD_VARIANTS, grayscale
    names = ["normal", *CVD_VARIANTS]
    rows = [np.asarray(mean_a, float), np.asarray(mean_b, float)]
    for va, vb in cvd_pairs(mean_a, mean_b):
        rows += [va, vb]
    rows += [grayscale(mean_a), grayscale(mean_b)]
    jab = to_perceptual(np.stack(rows), space)
    out = {name: float(delta_e(jab[2 * i], jab[2 * i + 1])) for i, name in enumerate(names)}
    out["grayscale_delta_j"] = float(abs(jab[-2, 0] - jab[-1, 0]))
    return out


def _finite(x, nd=6):
    """A JSON-safe float (None for NaN/inf)."""
    if x is None:
        return None
    x = float(x)
    return round(x, nd) if np.isfinite(x) else None


def _hex(mean_rgb) -> str | None:
    if not np.all(np.isfinite(mean_rgb)):
        return None
    r, g, b = (int(v) for v in linear_to_srgb8(np.asarray(mean_rgb)))
    return f"#{r:02X}{g:02X}{b:02X}"


def _swatches(mean_a, mean_b, px: int = 12) -> np.ndarray:
    """(rows*px, 2*px, 3) uint8 sRGB: rows normal, each CVD variant, grayscale; columns warm, cool team."""
    rows = [(np.asarray(mean_a), np.asarray(mean_b)), *cvd_pairs(mean_a, mean_b)]
    rows.append((grayscale(mean_a), grayscale(mean_b)))
    img = np.zeros((len(rows) * px, 2 * px, 3), np.uint8)
    for i, (a, b) in enumerate(rows):
        img[i * px:(i + 1) * px, :px] = linear_to_srgb8(a)
        img[i * px:(i + 1) * px, px:] = linear_to_srgb8(b)
    return img


# --------------------------------------------------------------------------------------------------
# one class and view
# --------------------------------------------------------------------------------------------------

def analyse_pair(fa: Frame, fb: Frame, space: str) -> dict | None:
    """Every number for one warm/cool frame pair; None when no pixel can be compared."""
    reg = team_region(fa, fb, space)
    if not reg["region_a"].any() or not reg["region_b"].any():
        return None
    ma, mb = mean_linear(fa, reg["region_a"]), mean_linear(fb, reg["region_b"])
    cmp = compare_means(ma, mb, space)
    ha, spread_a, na = circular_mean_hue(reg["jab_a"])
    hb, spread_b, nb = circular_mean_hue(reg["jab_b"])
    hue_ok = np.isfinite(ha) and np.isfinite(hb)
    wa = float(warmth(ha, space)) if np.isfinite(ha) else float("nan")
    wb = float(warmth(hb, space)) if np.isfinite(hb) else float("nan")
    de = reg["de"]
    return {"reg": reg, "mean_a": ma, "mean_b": mb, "cmp": cmp,
            "hue_a": ha, "hue_b": hb, "spread_a": spread_a, "spread_b": spread_b,
            "chromatic_a": na, "chromatic_b": nb,
            "hue_gap": float(abs(hue_difference(ha, hb))) if hue_ok else float("nan"),
            "warmth_a": wa, "warmth_b": wb,
            "per_pixel": ({"mean": float(de.mean()), "median": float(np.median(de)),
                           "p10": float(np.percentile(de, 10)), "p90": float(np.percentile(de, 90)),
                           "n": int(de.size)} if de.size else None)}


def estimate_accuracy(fa: Frame, fb: Frame, space: str, full: dict) -> dict:
    """|change| of each team-mean ΔE (keys of compare_means) and of the warmth difference ("warm_cool")
    when both frames are 2x area-downsampled (half resolution); {} when a frame is too small to halve."""
    if min(np.shape(fa.alpha)[:2] + np.shape(fb.alpha)[:2]) < 2:
        return {}
    half = analyse_pair(downsample_frame(fa, 2), downsample_frame(fb, 2), space)
    if half is None:
        return {}
    out = {k: abs(half["cmp"][k] - v) for k, v in full["cmp"].items()}
    w_full, w_half = full["warmth_a"] - full["warmth_b"], half["warmth_a"] - half["warmth_b"]
    if np.isfinite(w_full) and np.isfinite(w_half):
        out["warm_cool"] = abs(w_half - w_full)
    return out


def _delta_e_map(reg) -> np.ndarray | None:
    if reg["aligned"] is None:
        return None
    m = np.zeros(reg["aligned"].shape, np.float32)
    m[reg["aligned"]] = reg["de"]
    return m


def _class_view_findings(cls, view, fa, fb, thumbs, teams, space, th) -> tuple[list[Measurement], dict | None]:
    ta, tb = teams
    pair = f"{ta}|{tb}"
    unit = f"ΔE {SPACE_LABEL[space]}"
    unit_w = f"warmth difference (cos to the warm–cool axis, {SPACE_LABEL[space]})"
    res = analyse_pair(fa, fb, space)
    if res is None:
        reason = (f"no pixel of {cls} ({view}) is covered and finite in both the {ta} and the {tb} frame, "
                  "so the team colours could not be compared; check the alpha and the render")
        return [incomplete(CHECK, cls, pair, view, unit, reason, threshold=th["delta_e"]),
                incomplete(CHECK, cls, pair + ":cvd", view, unit, reason, threshold=th["delta_e_cvd"]),
                incomplete(CHECK, cls, pair + ":warm_cool", view, unit_w, reason, threshold=th["warm_cool"])], None
    cmp = res["cmp"]
    acc = estimate_accuracy(fa, fb, space, res)
    # thumbnail
    ta_f, tb_f = thumbs if thumbs is not None else (downsample_frame(fa, THUMBNAIL_FACTOR),
                                                    downsample_frame(fb, THUMBNAIL_FACTOR))
    try:
        thumb = analyse_pair(ta_f, tb_f, space)
    except ValueError:                      # a malformed thumbnail must not void the main finding
        thumb = None
    thumb_src = "Inputs.thumbnails" if thumbs is not None else f"{THUMBNAIL_FACTOR}x area downsample of the frames"
    thumb_d = {"source": thumb_src,
               "delta_e": _finite(thumb["cmp"]["normal"]) if thumb else None,
               "per_pixel_mean": _finite(thumb["per_pixel"]["mean"]) if thumb and thumb["per_pixel"] else None,
               "size_px": list(np.asarray(ta_f.alpha).shape)}
    cvd = {k: cmp[k] for k in CVD_VARIANTS}
    worst = min(cvd, key=lambda k: (cvd[k], k))
    region_px = int(res["reg"]["region_a"].sum())
    n_aligned = int(res["reg"]["aligned"].sum()) if res["reg"]["aligned"] is not None else None
    details = {
        "space": space, "teams": [ta, tb], "region": res["reg"]["source"], "region_px": region_px,
        "aligned_px": n_aligned,
        "region_fraction": _finite(region_px / n_aligned) if n_aligned else None,
        "mean_colour_srgb": {ta: _hex(res["mean_a"]), tb: _hex(res["mean_b"])},
        "delta_e_means": _finite(cmp["normal"]),
        "per_pixel": ({k: _finite(v) for k, v in res["per_pixel"].items()} if res["per_pixel"] else None),
        "hue_deg": {ta: _finite(res["hue_a"]), tb: _finite(res["hue_b"])},
        "hue_spread_deg": {ta: _finite(res["spread_a"]), tb: _finite(res["spread_b"])},
        "hue_gap_deg": _finite(res["hue_gap"]),
        "warmth": {ta: _finite(res["warmth_a"]), tb: _finite(res["warmth_b"])},
        "warm_reads_warm": bool(res["warmth_a"] > 0) if np.isfinite(res["warmth_a"]) else None,
        "cool_reads_cool": bool(res["warmth_b"] < 0) if np.isfinite(res["warmth_b"]) else None,
        "cvd_delta_e": {k: _finite(v) for k, v in cvd.items()},
        "cvd_worst": worst,
        "grayscale_delta_j": _finite(cmp["grayscale_delta_j"]),
        "thumbnail": thumb_d,
        "cvd_simulation": "Machado et al. 2009, linear RGB, clipped to [0,1]",
    }
    swatches = Picture(_swatches(res["mean_a"], res["mean_b"]),
                       f"{ta} (left) and {tb} (right) mean colours: normal, " + ", ".join(CVD_VARIANTS)
                       + ", grayscale (top to bottom)")
    dmap = _delta_e_map(res["reg"])
    evidence = [swatches,
                *([] if dmap is None else [Picture(dmap, f"per-pixel ΔE {SPACE_LABEL[space]} between {ta} and {tb}")]),
                PlotSeries(("normal", *CVD_VARIANTS, "thumbnail"),
                           (_finite(cmp["normal"]), *[_finite(cvd[k]) for k in CVD_VARIANTS], thumb_d["delta_e"]),
                           "viewing condition", unit)]
    out = []
    where = f"{cls} ({view})"
    tail = ""
    if thumb_d["delta_e"] is not None and thumb_d["delta_e"] < th["delta_e"].poor:
        tail = f"; at thumbnail size it is only {thumb_d['delta_e']:.1f}"
    out.append(measure(
        CHECK, cls, pair, view, cmp["normal"], unit, th["delta_e"],
        reason_if_bad=(f"{ta} and {tb} team colours of {where} differ by ΔE {cmp['normal']:.1f} {SPACE_LABEL[space]} "
                       f"(expected ≥ {th['delta_e'].good:g}){tail}; make the team-coloured parts "
                       f"({res['reg']['source']}) differ more in hue and lightness"),
        accuracy=_finite(acc.get("normal")), accuracy_method="change at half resolution (2x area downsample)",
        details=details, evidence=evidence))
    out.append(measure(
        CHECK, cls, pair + ":cvd", view, cvd[worst], unit, th["delta_e_cvd"],
        reason_if_bad=(f"under {worst.replace('_', ' severity ')} simulation the {ta} and {tb} colours of {where} "
                       f"differ by only ΔE {cvd[worst]:.1f} (expected ≥ {th['delta_e_cvd'].good:g}); add a "
                       "lightness or blue–yellow difference that colour-blind players can see"),
        accuracy=_finite(acc.get(worst)), accuracy_method="change at half resolution (2x area downsample)",
        details={"cvd_delta_e": details["cvd_delta_e"], "cvd_worst": worst, "space": space,
                 "cvd_simulation": details["cvd_simulation"],
                 "grayscale_delta_j": details["grayscale_delta_j"]},
        evidence=[swatches]))
    if np.isfinite(res["warmth_a"]) and np.isfinite(res["warmth_b"]):
        out.append(measure(
            CHECK, cls, pair + ":warm_cool", view, res["warmth_a"] - res["warmth_b"], unit_w, th["warm_cool"],
            reason_if_bad=(f"{ta} should read warmer than {tb}: in {where} warmth({ta}) = {res['warmth_a']:+.2f} "
                           f"(hue {res['hue_a']:.0f}°), warmth({tb}) = {res['warmth_b']:+.2f} "
                           f"(hue {res['hue_b']:.0f}°); shift {ta} toward red-orange and {tb} toward blue"),
            accuracy=_finite(acc.get("warm_cool")), accuracy_method="change at half resolution (2x area downsample)",
            details={"hue_deg": details["hue_deg"], "warmth": details["warmth"],
                     "hue_gap_deg": details["hue_gap_deg"], "warm_reads_warm": details["warm_reads_warm"],
                     "cool_reads_cool": details["cool_reads_cool"], "space": space}))
    else:
        out.append(incomplete(
            CHECK, cls, pair + ":warm_cool", view, unit_w,
            f"too few chromatic pixels (chroma ≥ 2) in the team-coloured region of {where} to give a hue; "
            f"{ta}: {res['chromatic_a']} px, {tb}: {res['chromatic_b']} px",
            threshold=th["warm_cool"], details={"chromatic_px": {ta: res["chromatic_a"], tb: res["chromatic_b"]}}))
    return out, res


# --------------------------------------------------------------------------------------------------
# the analyzer
# --------------------------------------------------------------------------------------------------

def _roster(means: dict, classes, views, teams, space, th) -> Measurement:
    """Smallest warm-vs-cool team-mean ΔE between two *different* classes, same view."""
    ta, tb = teams
    unit = f"ΔE {SPACE_LABEL[space]}"
    n = len(classes)
    mat = np.full((n, n), np.nan)
    best = None
    keys = list(means)                      # every team mean converted once, in one call
    jab = to_perceptual(np.array([m for k in keys for m in means[k]], float).reshape(-1, 3), space)
    warm = {k: jab[2 * i] for i, k in enumerate(keys)}
    cool = {k: jab[2 * i + 1] for i, k in enumerate(keys)}
    for i, ci in enumerate(classes):
        for j, cj in enumerate(classes):
            for v in views:
                if (ci, v) not in means or (cj, v) not in means:
                    continue
                d = float(delta_e(warm[(ci, v)], cool[(cj, v)]))
                if not np.isfinite(mat[i, j]) or d < mat[i, j]:
                    mat[i, j] = d
                if i != j and (best is None or d < best[0]):
                    best = (d, ci, cj, v)
    details = {"classes": classes, "rows": ta, "cols": tb, "space": space, "aggregate": "min over views",
               "matrix": [[_finite(x) for x in row] for row in mat]}
    evidence = []
    if np.isfinite(mat).any():
        closest = "" if best is None else (f" Closest pair of different classes: {ta} {best[1]} and {tb} {best[2]} "
                                           f"in the {best[3]} view, ΔE {best[0]:.1f}.")
        evidence.append(Matrix(
            "Team colours across classes", tuple(classes), tuple(classes),
            tuple(tuple(row) for row in details["matrix"]), f"{ta} class", f"{tb} class",
            (th["delta_e"].poor, th["delta_e"].good), higher_is_worse=False,
            note=("ΔE between the team-mean colours of every pair of classes (min over views); red where the "
                  "teams come closer than the threshold asks (full red at its fail point)." + closest)))
    if best is None:
        return incomplete(CHECK, "roster", f"{ta}|{tb}", None, unit,
                          "needs two classes with both team frames in a shared view to compare across classes",
                          threshold=th["delta_e"], details=details, evidence=evidence)
    d, ci, cj, v = best
    details["closest_pair"] = {ta: ci, tb: cj, "view": v, "delta_e": _finite(d)}
    evidence.append(PlotSeries(tuple(classes), tuple(_finite(mat[i].min()) if np.isfinite(mat[i]).any() else None
                                                     for i in range(n)),
                               f"{ta} class", f"closest {tb} ({unit})", threshold=th["delta_e"].good))
    return measure(CHECK, "roster", f"{ta}|{tb}", None, d, unit, th["delta_e"],
                   reason_if_bad=(f"{ta} {ci} and {tb} {cj} are only ΔE {d:.1f} {SPACE_LABEL[space]} apart in the "
                                  f"{v} view (expected ≥ {th['delta_e'].good:g}); a player could take one team's "
                                  f"{ci} for the other team's {cj}"),
                   details=details, evidence=evidence)


def run(inputs: Inputs, thresholds) -> list[Measurement]:
    """Team separation per class × view and across the roster (module docstring); each class is graded
    with its own thresholds where it has them. The roster finding also carries the colour-blind,
    grayscale and thumbnail previews of every frame (readkit.analyzers.team_previews), unless
    inputs.evidence is False."""
    out = _findings(inputs, Grading.of(thresholds, THRESHOLDS))
    if inputs.evidence:
        roster = next(m for m in out if m.subject == "roster")
        roster.evidence.extend(preview_evidence(inputs.frames, inputs.thumbnails))
    return out


def _findings(inputs: Inputs, grading: Grading) -> list[Measurement]:
    """Every finding of run(), without the previews."""
    th = dict(grading)
    space = inputs.colour_space
    if space not in SPACE_LABEL:
        return [incomplete(CHECK, "roster", None, None, "ΔE",
                           f"settings colour_space {space!r}: expected one of {', '.join(SPACE_LABEL)}")]
    unit = f"ΔE {SPACE_LABEL[space]}"
    teams = list(inputs.teams)
    if len(teams) < 2:
        return [incomplete(CHECK, "roster", None, None, unit,
                           f"needs two teams to compare, Inputs.teams is {teams!r}", threshold=th["delta_e"])]
    teams = teams[:2]
    ta, tb = teams
    keys = [k for k in inputs.frames if k[1] in teams]
    classes = list(dict.fromkeys(k[0] for k in keys))
    views = list(dict.fromkeys(k[2] for k in keys))
    out: list[Measurement] = []
    means: dict = {}
    for cls in classes:
        th_c = grading.for_subject(cls)
        for view in views:
            fa, fb = inputs.frames.get((cls, ta, view)), inputs.frames.get((cls, tb, view))
            if fa is None and fb is None:
                continue
            if fa is None or fb is None:
                missing = ta if fa is None else tb
                out.append(incomplete(CHECK, cls, f"{ta}|{tb}", view, unit,
                                      f"no {missing} frame of {cls} in the {view} view to compare with",
                                      threshold=th_c["delta_e"]))
                continue
            ka, kb = inputs.thumbnails.get((cls, ta, view)), inputs.thumbnails.get((cls, tb, view))
            thumbs = (ka, kb) if ka is not None and kb is not None else None
            try:
                found, res = _class_view_findings(cls, view, fa, fb, thumbs, teams, space, th_c)
            except ValueError as exc:
                out.append(incomplete(CHECK, cls, f"{ta}|{tb}", view, unit, f"{cls} {view}: {exc}",
                                      threshold=th_c["delta_e"]))
                continue
            out.extend(found)
            if res is not None:
                means[(cls, view)] = (res["mean_a"], res["mean_b"])
    if not classes:
        out.append(incomplete(CHECK, "roster", f"{ta}|{tb}", None, unit,
                              f"no frames of team {ta} or {tb} were given", threshold=th["delta_e"]))
        return out
    out.append(_roster(means, classes, views, teams, space, th))
    return out


ANALYZER = Analyzer(
    id=CHECK,
    title="RED and BLU read apart at a glance",
    failure_title="RED and BLU are too close to tell apart",
    label="team",
    explanation=(
        "Friend or foe is the first thing a player reads, and it is carried by colour: RED warm, BLU cool. "
        "For each class and view this check compares the RED and BLU renders of the same pose pixel by "
        "pixel, finds the parts the team materials change, and measures how far apart the two teams' "
        "average colours are in a perceptual colour space (CAM16-UCS unless the roster says otherwise; "
        "ΔE 1 is about a just-noticeable difference). It also checks that RED's hue sits on the warm side "
        "and BLU's on the cool side, and repeats the distance as seen by colour-blind players (protan, "
        "deutan, tritan, full and partial), in grayscale and at gameplay thumbnail size. Across the "
        "roster, no RED character may come close to any BLU character of another class."),
    needs=Needs(shading=True, aovs=frozenset({"coverage"})),
    metrics=METRICS,
    run=run,
    reads=frozenset({"frames", "thumbnails"}),
    evidence=frozenset({Picture.KIND, PlotSeries.KIND, Matrix.KIND, ImageGrid.KIND}),
)
