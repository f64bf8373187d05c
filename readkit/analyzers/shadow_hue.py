"""shadow_hue_shift: shadows go cool, not black (ANALYZERS.md §5; SHADING.md §1-4).

From a render (AOVs "ndotl" (H,W,L) unclamped and "albedo" (H,W,3) linear), covered pixels are binned
by the key light's n·l into 8 bins over [-1, 1] (width 0.25). Per bin, in Inputs.colour_space
(default CAM16-UCS): mean lightness J', mean chroma C' of the shaded colour, the chroma-weighted
circular mean hue of the shaded colour and of the albedo (readkit.colour.circular_mean_hue, chroma
floor 2), their signed difference (hue_difference) and the warmth shift
warmth(shaded hue) − warmth(albedo hue) (readkit.colour.warmth: +1 orange-red, −1 blue).

Three pools of pixels decide the sub-criteria:
  shadow      n·l < −0.25 (n·l < 0 when fewer than MIN_POOL pixels face that far away),
  terminator  |n·l| < 0.25,
  lit         n·l ≥ 0.5 (n·l ≥ 0.25 as fallback).
Sub-criteria (each in details with pass/fail):
  not_black      J'(shadow) / J'(lit) ≥ 0.25                     ("cool, not black")
  shadows_cool   warmth(albedo) − warmth(shaded) > 0.02 in the shadow pool
  lit_warmer     warmth(lit shaded) − warmth(shadow shaded) > 0.02
  chroma_peak_at_terminator   the bin of highest mean chroma has |centre| < 0.25
  terminator_red the terminator's shaded hue is ≥ 2° closer to red (hue of linear (1,0,0)) than its albedo's
An achromatic albedo (grey paint) has warmth 0 (neutral); an achromatic shaded pool has no hue.

Main value: the **cool shift** of the shadows, warmth(albedo hue) − warmth(shaded hue) over the shadow
pool (warmth units, −2..2; > 0 = shadows cooler than the paint). An achromatic shadow has no hue;
its cool shift counts as 0 (no shift toward cool measured). The finding fails whatever the value when the
shadows go to black (not_black fails) or do not cool (shadows_cool fails): Lambert without ambient fails, Gooch and a TF2 cool-shadow
warp pass. For a paint already at the cool pole (blue), the shift cannot be positive: read
lit_warmer and not_black in details.

On a plain image (no AOVs, or Frame.source "image") the value is an **estimate**: pixels are grouped
into regions of similar albedo (part labels when present; otherwise k-means, k ≤ 3, fixed seed, on
a'b' of the brighter half of the chromatic pixels, merging centres closer than 8, every other pixel
joining the region of its nearest clustered neighbour); inside each region the darkest 20 % of
pixels (by J') stand for the shadow and the brightest 20 % for the lit paint; pools are pooled over
regions. Reason and details say "estimate".

Accuracy: change of the value at half resolution (2x2 box mean of image and AOVs).
"""
from __future__ import annotations

import numpy as np

from reference_shading.plan import Needs
from readkit.analyzers.base import Analyzer, Inputs, Measurement, Threshold, incomplete, measure
from readkit.analyzers.bands import clean, figure_mask, finite_or_none, half_resolution
from readkit.colour import (SPACE_LABEL, chroma, circular_mean_hue, hue_angle, hue_difference,
                            to_perceptual, warmth)

ID = "shadow_hue_shift"
N_BINS = 8
MIN_POOL = 12
MIN_BIN = 3
NOT_BLACK_FLOOR = 0.25
TERMINATOR = 0.25
QUANTILE = 0.2
MARGIN = 0.02         # warmth units: smaller shifts are numerical (CAM16 hue drifts slightly with J')
RED_MARGIN = 2.0      # degrees: the terminator must be this much closer to red than the albedo


def _pool_stats(jab_s, jab_a, space):
    """Lightness, chroma, hues and warmths of one pool of pixels (shaded jab_s, albedo jab_a or None)."""
    hs, spread, n_chrom = circular_mean_hue(jab_s)
    out = {"n": int(len(jab_s)), "J": float(jab_s[:, 0].mean()), "chroma": float(chroma(jab_s).mean()),
           "hue": finite_or_none(hs), "hue_spread": finite_or_none(spread), "n_chromatic": n_chrom,
           "warmth": finite_or_none(warmth(hs, space)) if np.isfinite(hs) else None}
    if jab_a is not None:
        ha, _, _ = circular_mean_hue(jab_a)
        out["albedo_J"] = float(jab_a[:, 0].mean())
        out["albedo_hue"] = finite_or_none(ha)
        out["albedo_warmth"] = finite_or_none(warmth(ha, space)) if np.isfinite(ha) else 0.0   # grey: neutral
        out["hue_shift"] = (finite_or_none(hue_difference(hs, ha))
                            if np.isfinite(hs) and np.isfinite(ha) else None)
    return out


def bin_stats(jab_s, jab_a, ndotl, space) -> list[dict]:
    """Per n·l bin (8 over [-1,1]): centre, n and the pool statistics (None fields for bins < MIN_BIN px)."""
    edges = np.linspace(-1.0, 1.0, N_BINS + 1)
    idx = np.clip(np.digitize(ndotl, edges) - 1, 0, N_BINS - 1)
    out = []
    for b in range(N_BINS):
        sel = idx == b
        row = {"center": float(0.5 * (edges[b] + edges[b + 1])), "n": int(sel.sum())}
        if sel.sum() >= MIN_BIN:
            row.update(_pool_stats(jab_s[sel], jab_a[sel], space))
            row["warmth_shift"] = (row["warmth"] - row["albedo_warmth"]
                                   if row["warmth"] is not None and row["albedo_warmth"] is not None else None)
        out.append(row)
    return out


def _red_hue(space):
    return float(hue_angle(to_perceptual(np.array([1.0, 0.0, 0.0]), space)))


def criteria(shadow, lit, term, bins, space) -> dict:
    """The sub-criteria of the module doc, each {"value", "pass"} (pass False when not measurable)."""
    c = {}
    ratio = shadow["J"] / lit["J"] if lit["J"] > 1e-9 else None
    c["not_black"] = {"value": ratio, "floor": NOT_BLACK_FLOOR,
                      "pass": ratio is not None and ratio >= NOT_BLACK_FLOOR}
    cool = cool_shift(shadow)
    c["shadows_cool"] = {"value": cool, "pass": cool > MARGIN,
                         "hue_defined": shadow["warmth"] is not None}
    lw = (lit["warmth"] - shadow["warmth"]) if lit["warmth"] is not None and shadow["warmth"] is not None else None
    c["lit_warmer"] = {"value": lw, "pass": lw is not None and lw > MARGIN}
    chromas = [(b["chroma"], b["center"]) for b in bins if "chroma" in b]
    peak = max(chromas)[1] if chromas else None
    c["chroma_peak_at_terminator"] = {"value": peak, "pass": peak is not None and abs(peak) < TERMINATOR}
    if term is not None and term.get("hue") is not None and term.get("albedo_hue") is not None:
        red = _red_hue(space)
        d_s = abs(float(hue_difference(term["hue"], red)))
        d_a = abs(float(hue_difference(term["albedo_hue"], red)))
        c["terminator_red"] = {"value": d_a - d_s, "pass": d_a - d_s >= RED_MARGIN,
                               "note": "degrees closer to red than the albedo"}
    else:
        c["terminator_red"] = {"value": None, "pass": False, "note": "terminator hue not measurable"}
    return c


def cool_shift(shadow) -> float:
    """warmth(albedo) − warmth(shaded) of a pool; 0 when the shaded pool is achromatic (no hue)."""
    if shadow.get("warmth") is None or shadow.get("albedo_warmth") is None:
        return 0.0
    return float(shadow["albedo_warmth"] - shadow["warmth"])


def _pick(ndotl, first, fallback):
    sel = first(ndotl)
    return sel if sel.sum() >= MIN_POOL else fallback(ndotl)


def analyse_render(frame, space):
    """Pools, bins and criteria from the ndotl and albedo AOVs; (result, None) or (None, reason)."""
    ndl = np.asarray(frame.aovs["ndotl"], float)
    if ndl.ndim == 2:
        ndl = ndl[..., None]
    k = int(frame.key_light)
    if ndl.shape[:2] != np.asarray(frame.alpha).shape or not 0 <= k < ndl.shape[-1]:
        raise ValueError(f"frame aov 'ndotl' {ndl.shape}: expected (H,W,L) with key light {k} < L")
    alb = np.asarray(frame.aovs["albedo"], float)
    if alb.shape != np.asarray(frame.rgb).shape:
        raise ValueError(f"frame aov 'albedo' {alb.shape}: expected {np.asarray(frame.rgb).shape}")
    nk = ndl[..., k]
    mask = figure_mask(frame) & np.isfinite(nk) & np.all(np.isfinite(alb), axis=-1)
    if mask.sum() < 2 * MIN_POOL:
        return None, f"only {int(mask.sum())} covered pixels with n·l and albedo"
    n = np.clip(nk[mask], -1.0, 1.0)
    jab_s = to_perceptual(np.asarray(frame.rgb, float)[mask], space)
    jab_a = to_perceptual(alb[mask], space)
    shadow = _pick(n, lambda x: x < -0.25, lambda x: x < 0.0)
    lit = _pick(n, lambda x: x >= 0.5, lambda x: x >= 0.25)
    term = np.abs(n) < TERMINATOR
    if shadow.sum() < MIN_POOL or lit.sum() < MIN_POOL:
        return None, (f"too few pixels face away from ({int(shadow.sum())}) or toward ({int(lit.sum())}) the "
                      "key light; use a view where the key light leaves a shadow side")
    ps, pl = _pool_stats(jab_s[shadow], jab_a[shadow], space), _pool_stats(jab_s[lit], jab_a[lit], space)
    pt = _pool_stats(jab_s[term], jab_a[term], space) if term.sum() >= MIN_BIN else None
    if pl["J"] <= 1e-6:
        return None, "the lit side is black too: nothing to compare the shadows with"
    bins = bin_stats(jab_s, jab_a, n, space)
    return {"method": "aovs", "shadow": ps, "lit": pl, "terminator": pt, "bins": bins,
            "criteria": criteria(ps, pl, pt, bins, space),
            "pools": {"shadow": "n·l < -0.25" if np.all(n[shadow] < -0.25) else "n·l < 0 (fallback)",
                      "lit": "n·l >= 0.5" if np.all(n[lit] >= 0.5) else "n·l >= 0.25 (fallback)"}}, None


def albedo_regions(jab, mask, labels=None) -> np.ndarray:
    """(H,W) int region id of similar albedo per mask pixel (-1 outside); see the module doc."""
    from scipy.cluster.vq import kmeans2
    from scipy.ndimage import distance_transform_edt

    region = np.full(mask.shape, -1, int)
    if labels is not None:
        region[mask] = np.asarray(labels)[mask]
        return region
    J, C = jab[..., 0], chroma(jab)
    ref = mask & (C >= 2.0)
    if ref.sum() >= 2:
        ref &= J >= np.median(J[ref])
    if ref.sum() < 6:
        region[mask] = 0
        return region
    ab = jab[ref][:, 1:]
    k = int(min(3, ref.sum() // 2))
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


def analyse_image(frame, space):
    """The image estimate of the module doc; (result, None) or (None, reason)."""
    mask = figure_mask(frame)
    if mask.sum() < 2 * MIN_POOL:
        return None, f"only {int(mask.sum())} covered pixels"
    jab = np.zeros(mask.shape + (3,))
    jab[mask] = to_perceptual(np.asarray(frame.rgb, float)[mask], space)
    region = albedo_regions(jab, mask, frame.labels)
    dark, bright = np.zeros_like(mask), np.zeros_like(mask)
    used = []
    for r in np.unique(region[mask]):
        sel = mask & (region == r)
        if sel.sum() < 2 * MIN_BIN / QUANTILE:
            continue
        J = jab[..., 0]
        lo, hi = np.quantile(J[sel], [QUANTILE, 1.0 - QUANTILE])
        if hi - lo < 1e-6:          # flat region: no shading to read; its pixels are both pools
            d, b = sel, sel
        else:
            d, b = sel & (J <= lo), sel & (J >= hi)
        dark |= d
        bright |= b
        used.append({"region": int(r), "n": int(sel.sum()), "J_dark": float(J[d].mean()),
                     "J_bright": float(J[b].mean())})
    if dark.sum() < MIN_BIN or bright.sum() < MIN_BIN:
        return None, "no region of similar colour large enough to compare its dark and bright pixels"
    # the bright pixels of each region stand for its albedo
    ps = _pool_stats(jab[dark], None, space)
    pl = _pool_stats(jab[bright], None, space)
    if pl["J"] <= 1e-6:
        return None, "the image is black: nothing to compare"
    ps["albedo_hue"] = pl["hue"]
    ps["albedo_warmth"] = pl["warmth"] if pl["warmth"] is not None else 0.0     # grey paint: neutral
    ps["hue_shift"] = (finite_or_none(hue_difference(ps["hue"], pl["hue"]))
                       if ps["hue"] is not None and pl["hue"] is not None else None)
    c = {"not_black": None, "shadows_cool": None, "lit_warmer": None}
    crit = criteria(ps, pl, None, [], space)
    for k in c:
        c[k] = crit[k]
    return {"method": "estimate", "shadow": ps, "lit": pl, "terminator": None, "bins": [],
            "criteria": c, "regions": used,
            "pools": {"shadow": f"darkest {QUANTILE:.0%} per region", "lit": f"brightest {QUANTILE:.0%} per region"}}, None


def analyse(frame, space):
    if frame.source != "image" and "ndotl" in frame.aovs and "albedo" in frame.aovs:
        return analyse_render(frame, space)
    return analyse_image(frame, space)


def estimate_accuracy(frame, space, value) -> float | None:
    """|value − value at half resolution| (None when the frame cannot be halved or measured there)."""
    half = half_resolution(frame)
    if half is None:
        return None
    a, _ = analyse(half, space)
    return None if a is None else abs(value - cool_shift(a["shadow"]))


def _evidence(a, space):
    bins = [b for b in a["bins"] if "J" in b]
    if not bins:
        s, l = a["shadow"], a["lit"]
        return {"plot": {"x": ["shadow", "lit"], "y": [s["J"], l["J"]], "xlabel": "pool (estimate)",
                         "ylabel": f"J' {SPACE_LABEL[space]}"}}
    x = [b["center"] for b in bins]
    return {"plot": {"x": x, "y": [b["warmth_shift"] for b in bins], "xlabel": "key-light n·l (bin centre)",
                     "ylabel": "warmth(shaded) − warmth(albedo)"},
            "plots": [{"x": x, "y": [b["J"] for b in bins], "xlabel": "key-light n·l",
                       "ylabel": f"J' {SPACE_LABEL[space]}"},
                      {"x": x, "y": [b["chroma"] for b in bins], "xlabel": "key-light n·l",
                       "ylabel": f"chroma {SPACE_LABEL[space]}"}]}


def measure_frame(frame, space, threshold, key) -> Measurement:
    cls, team, view = key
    unit = f"warmth shift ({SPACE_LABEL[space]} hue)"
    a, why = analyse(frame, space)
    if a is None:
        return incomplete(ID, cls, team, view, unit, why, threshold)
    value = cool_shift(a["shadow"])
    crit = a["criteria"]
    est = a["method"] == "estimate"
    details = {"method": a["method"], "pools": a["pools"], "criteria": crit, "shadow": a["shadow"],
               "lit": a["lit"], "terminator": a["terminator"], "bins": a["bins"], "colour_space": space}
    if est:
        details["regions"] = a["regions"]
    pre = "estimate from lightness quantiles of a plain image: " if est else ""
    failed = [k for k, v in crit.items() if not v["pass"]]
    ratio = crit["not_black"]["value"]
    if not crit["not_black"]["pass"]:
        reason = (f"{pre}shadows go to black (shadow/lit lightness {0.0 if ratio is None else ratio:.2f}, "
                  f"expected ≥ {NOT_BLACK_FLOOR}); add cool ambient or a warp ramp that keeps the shadow side "
                  "coloured — see the lightness by n·l plot")
    else:
        reason = (f"{pre}shadow cool shift {value:+.2f} (warmth of paint minus warmth of shadow; expected ≥ "
                  f"{threshold.good:g}); failed sub-criteria: {', '.join(failed) or 'none'} — see the warmth "
                  "shift by n·l plot")
    m = measure(ID, cls, team, view, value, unit, threshold, reason_if_bad=reason,
                accuracy=finite_or_none(estimate_accuracy(frame, space, value)),
                accuracy_method="change at half resolution (2x2 box mean)",
                details=clean(details), evidence=_evidence(a, space))
    if not crit["not_black"]["pass"] or not crit["shadows_cool"]["pass"]:
        m.status, m.reason = "fail", reason         # black or not cooler shadows fail whatever the grade
    elif est and m.status == "pass":
        m.reason = reason
    return m


def run(inputs: Inputs, thresholds: dict[str, Threshold]) -> list[Measurement]:
    th = thresholds.get("cool_shift", THRESHOLDS["cool_shift"])
    return [measure_frame(fr, inputs.colour_space, th, key) for key, fr in sorted(inputs.frames.items())]


THRESHOLDS = {"cool_shift": Threshold(good=0.1, poor=0.02)}

ANALYZER = Analyzer(
    id=ID,
    title="Shadows go cool, not black",
    failure_title="Shadows go black or stay warm",
    explanation=("The illustrative style shifts hue from warm on the lit side to cool in shadow and keeps "
                 "the shadow side light and coloured, with the most saturated, slightly reddened colour at "
                 "the terminator. Using the render's per-pixel n·l and albedo, this check bins the character "
                 "by how much it faces the key light and measures, per bin, the hue of the shaded colour "
                 "against the paint's own hue, its chroma and its lightness. The headline number is how far "
                 "the shadows move toward blue; it fails when shadows go to black whatever their hue. On a "
                 "plain image it compares the dark and bright pixels of each same-coloured region and says "
                 "the result is an estimate."),
    needs=Needs(shading=True, aovs=frozenset({"coverage", "ndotl", "albedo"})),
    thresholds=THRESHOLDS,
    run=run,
    works_on_images=True,
    needs_silhouettes=False,
)
