"""The HTML report art leads read: `render_html(result) -> str`, one self-contained page.

Lighthouse style (ARCHITECTURE.md): the verdict first — the overall status, then per check id a
score gauge (mean of its findings' 0–100 scores, base.Threshold.score) with pass/warn/fail/
incomplete/error counts, then per class its status on every check — and after it the evidence an
art lead needs to act, one section per check: what each failing finding measured, what was expected
(the threshold) and where to look (its reason), with the renders, silhouette sheet, most confusable
pair, confusion matrix, plots by class, CVD and grayscale previews and gameplay-size thumbnails.

The page has no script and no external resource: images are PNG data URIs, CSS is inline, and a
Content-Security-Policy meta forbids anything else. Every name from the roster goes through jinja2's
autoescape. The same AuditResult gives the same string (no clock; only report["timings"] is shown).
"""
from __future__ import annotations

import json
import math
import re
from pathlib import Path

import jinja2
import numpy as np

from readkit.report import plots
from readkit.analyzers.base import STATUS_RANK, STATUSES, finding_key, score_band, worst_status
from readkit.audit.result import AuditResult

TEMPLATE_DIR = Path(__file__).parent / "templates"
TEMPLATE = "report.html.j2"
CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"

RENDER_PX = 128        # longest side of a render thumbnail in the grids
COMPARE_PX = 80        # longest side of each team image in the previews-by-class table
FINDING_RENDER_PX = 160  # the renders shown with a finding that needs attention
RENDER_MIN_PX = 96     # renders smaller than this are enlarged (whole factor) in the grids
PREVIEW_PX = 96
EVIDENCE_PX = 200
EVIDENCE_MIN_PX = 120  # small evidence images are enlarged (whole factor, pixelated) to about this
SILHOUETTE_PX = 96

# captions for evidence images an analyzer leaves uncaptioned, by (check id, evidence key)
DEFAULT_CAPTIONS = {
    ("rim_highlight", "image"): "edge band minus interior lightness ΔJ' (red: edge brighter = rim; blue: darker = outline)",
    ("chest_contrast", "image"): "edge energy of lightness (Sobel J'): where local detail draws the eye",
}


# --------------------------------------------------------------------------------------------------
# small formatting helpers
# --------------------------------------------------------------------------------------------------

def format_number(v) -> str:
    """A value for people: 3 significant digits below 10, one decimal below 100 (none when it is 0),
    integers above; "–" for None and non-finite values."""
    if v is None:
        return "–"
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    if not math.isfinite(f):
        return "–"
    a = abs(f)
    if a >= 100:
        return f"{f:.0f}"
    if a >= 10:
        return f"{f:.1f}".removesuffix(".0")
    return f"{f:.3g}"


def expected_text(threshold) -> str:
    """"pass ≥ good, fail < poor" (or ≤ / > when lower is better) from a threshold dict or Threshold."""
    if threshold is None:
        return "no threshold (informative only)"
    if not isinstance(threshold, dict):
        threshold = threshold.to_dict()
    good, poor = threshold.get("good"), threshold.get("poor")
    if good is None or poor is None:
        return "no threshold (informative only)"
    higher = threshold.get("direction", "higher_is_better" if good > poor else "lower_is_better") == "higher_is_better"
    if higher:
        return f"pass at ≥ {format_number(good)}, fail below {format_number(poor)}"
    return f"pass at ≤ {format_number(good)}, fail above {format_number(poor)}"


def status_class(status) -> str:
    """A CSS class for a status string (unknown statuses get a neutral class, never raw text)."""
    return status if status in STATUSES else "other"


def anchor(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "-", str(text))


def entry_key(check: dict) -> str:
    """A report entry's key (subject::team::view::id, made from its fields when it has none)."""
    if check.get("key"):
        return str(check["key"])
    return finding_key(check.get("subject"), check.get("team"), check.get("view"), check.get("id"))


def _measurement_for(index: dict, check: dict):
    """The Measurement behind a report entry: same subject::team::view::id (report_json appends
    "#2", "#3" ... to repeated keys, so among repeats the n-th with the same status), or None."""
    key = entry_key({k: v for k, v in check.items() if k != "key"})
    found = index.get(key, [])
    same = [m for m in found if m.status == check.get("status")] or found
    n = 1
    tail = str(check.get("key") or "").rpartition("#")[2]
    if "#" in str(check.get("key") or "") and tail.isdigit():
        n = int(tail)
    return same[min(n, len(same)) - 1] if same else None


def _json(obj) -> str:
    def default(o):
        if isinstance(o, np.ndarray):
            return f"<array {o.shape} {o.dtype}>"
        if isinstance(o, (np.floating, np.integer, np.bool_)):
            return o.item()
        return str(o)
    return json.dumps(obj, indent=1, ensure_ascii=False, default=default)


def _roster_path(report: dict) -> str | None:
    """The roster file as the report gives it (relative; never resolved here)."""
    return str(report["roster_file"]) if report.get("roster_file") else None


def _baseline_counts(checks: list[dict]) -> list[tuple[str, int]]:
    """(mark, count) for findings marked against a baseline (new, fixed, unchanged), in that order."""
    marks = [c["baseline"] for c in checks if c.get("baseline")]
    order = _ordered(["new", "fixed", "unchanged", *marks])
    return [(m, marks.count(m)) for m in order if marks.count(m)]


def _subject_classes(subject: str) -> list[str]:
    if subject in (None, "roster"):
        return []
    return [s for s in str(subject).split("|") if s]


def _ordered(items) -> list:
    return list(dict.fromkeys(items))


# --------------------------------------------------------------------------------------------------
# the verdict
# --------------------------------------------------------------------------------------------------

def _check_ids(result: AuditResult) -> list[str]:
    """Analyzer (registry) order first, then any other id found in the report, in report order."""
    from_checks = [c.get("id") for c in result.report.get("checks", [])]
    return _ordered([*result.analyzers.keys(), *from_checks])


def _mean_score(checks: list[dict]) -> float | None:
    s = [float(c["score"]) for c in checks if isinstance(c.get("score"), (int, float)) and math.isfinite(c["score"])]
    return sum(s) / len(s) if s else None


def _counts(checks: list[dict]) -> dict[str, int]:
    out = {s: 0 for s in STATUSES}
    for c in checks:
        st = c.get("status", "error")
        out[st] = out.get(st, 0) + 1
    return out


def _gauge(score) -> dict:
    """Numbers for the inline SVG gauge: circle of circumference 100, arc length = score."""
    return {"score": None if score is None else int(round(score)),
            "arc": 0.0 if score is None else round(max(0.0, min(100.0, score)), 1),
            "band": score_band(score)}


def _title(analyzer, check_id: str, failing: bool) -> str:
    if analyzer is None:
        return check_id
    return analyzer.failure_title if failing else analyzer.title


def _verdict_rows(result, ids, by_id) -> list[dict]:
    rows = []
    for cid in ids:
        checks = by_id.get(cid, [])
        counts = _counts(checks)
        failing = counts.get("fail", 0) > 0 or counts.get("error", 0) > 0
        score = _mean_score(checks)
        rows.append({"id": cid, "anchor": "check-" + anchor(cid), "n": len(checks),
                     "title": _title(result.analyzers.get(cid), cid, failing),
                     "status": worst_status(c.get("status", "error") for c in checks) if checks else None,
                     "gauge": _gauge(score), "counts": [(s, counts[s]) for s in counts if counts[s]]})
    return rows


def headline(check_rows: list[dict]) -> str:
    """One sentence under the verdict: how many checks fail, warn, are incomplete or pass."""
    n = len(check_rows)
    if n == 0:
        return "No check was run."
    by = {}
    for r in check_rows:
        by.setdefault(r["status"] or "no findings", []).append(r)
    parts = []
    for st, verb in (("error", "could not be fully audited"), ("fail", "fail"), ("warn", "warn"),
                     ("incomplete", "are incomplete"), ("pass", "pass"), ("no findings", "have no findings")):
        k = len(by.get(st, []))
        if k:
            verb = {"fail": "fails", "warn": "warns", "pass": "passes", "are incomplete": "is incomplete",
                    "have no findings": "has no findings"}.get(verb, verb) if k == 1 else verb
            parts.append(f"{k} {verb}")
    return f"{n} check{'s' if n != 1 else ''}: " + ", ".join(parts) + "."


def _classes(result) -> list[str]:
    names = [k[0] for k in result.renders] + [k[0] for k in result.silhouettes]
    for c in result.report.get("checks", []):
        names.extend(_subject_classes(c.get("subject")))
    return _ordered(names)


def _class_rows(result, ids, by_id, classes) -> list[dict]:
    rows = []
    for cls in classes:
        cells = []
        for cid in ids:
            mine = [c for c in by_id.get(cid, []) if cls in _subject_classes(c.get("subject"))]
            counts = _counts(mine)
            cells.append({"id": cid, "status": worst_status(c.get("status", "error") for c in mine),
                          "counts": ", ".join(f"{n} {s}" for s, n in counts.items() if n)})
        rows.append({"name": cls, "cells": cells,
                     "status": worst_status(c["status"] for c in cells if c["status"])})
    return rows


# --------------------------------------------------------------------------------------------------
# evidence
# --------------------------------------------------------------------------------------------------

def picture(img: np.ndarray, max_px: int | None, min_px: int = 0, alt: str = "") -> dict:
    """{uri, w, h, pixelated, alt}: the PNG shrunk to fit max_px; when smaller than min_px it is
    shown enlarged by the largest whole factor (at most 8, pixelated) that still fits max_px, so a
    12-px swatch or a 24-px mask can be read."""
    a = np.asarray(img)
    h, w = a.shape[:2]
    if max_px is not None and max(h, w) > max_px:
        k = max_px / max(h, w)
        h, w = max(1, round(h * k)), max(1, round(w * k))
    f = min(8, max(1, (max_px or min_px) // max(h, w))) if min_px and max(h, w) < min_px else 1
    return {"uri": plots.image_uri(a, max_px=max_px), "w": int(w * f), "h": int(h * f),
            "pixelated": f > 1, "alt": alt}


def _evidence_images(check_id: str, evidence: dict) -> list[dict]:
    """Every array in a Measurement's evidence as {uri, caption, alt}, in evidence order."""
    captions = evidence.get("captions") or {}
    out = []
    for key, val in evidence.items():
        if key in ("captions", "plot", "plots") or not isinstance(val, np.ndarray):
            continue
        cap = str(captions.get(key) or DEFAULT_CAPTIONS.get((check_id, key)) or key.replace("_", " "))
        if val.ndim == 2 and val.dtype != np.bool_ and val.dtype != np.uint8:
            cap = f"{cap} (colour scale: {plots.scalar_map_legend(val)})"
        try:
            pic = picture(val, EVIDENCE_PX, min_px=EVIDENCE_MIN_PX, alt=cap)
        except ValueError:
            continue
        out.append({**pic, "caption": cap})
    return out


def _plot_slots(evidence: dict) -> list[dict]:
    slots = []
    if isinstance(evidence.get("plot"), dict):
        slots.append(evidence["plot"])
    slots.extend(p for p in (evidence.get("plots") or []) if isinstance(p, dict))
    return slots


def _has_negative(ys) -> bool:
    return any(isinstance(y, (int, float)) and math.isfinite(y) and y < 0 for y in ys)


TEAM_LINE_COLOURS = {"red": "#d62728", "blu": "#1f77b4", "blue": "#1f77b4"}
VIEW_LINE_STYLES = (("-", "o"), ("--", "s"), (":", "^"), ("-.", "D"))


def _line_styles(findings: list[dict]) -> dict:
    """(team, view) -> matplotlib style: RED red and BLU blue (other teams take the remaining
    colours in turn), one dash pattern and marker per view, the same on every plot of the page."""
    teams = _ordered(f["team"] for f in findings)
    views = _ordered(f["view"] for f in findings)
    spare = [c for c in plots.LINE_COLOURS if c not in TEAM_LINE_COLOURS.values()]
    colour, k = {}, 0
    for t in teams:
        first = str(t or "").split("|")[0].split(":")[0].lower()
        if first in TEAM_LINE_COLOURS and "|" not in str(t or ""):
            colour[t] = TEAM_LINE_COLOURS[first]
        else:
            colour[t] = spare[k % len(spare)]
            k += 1
    return {(t, v): {"color": colour[t], "linestyle": VIEW_LINE_STYLES[i % 4][0], "marker": VIEW_LINE_STYLES[i % 4][1]}
            for t in teams for i, v in enumerate(views)}


def _class_plots(check_id: str, findings: list[dict], classes: list[str]) -> list[dict]:
    """One figure per subject and plot slot, overlaying that subject's findings (label: team view),
    subjects in roster order (`classes`, then any other subject in report order)."""
    styles = _line_styles(findings)
    groups: dict = {}
    for f in findings:
        if f["subject"] == "roster":
            continue
        for i, p in enumerate(f["plot_slots"]):
            label = " ".join(str(x) for x in (f["team"], f["view"]) if x) or f["subject"]
            groups.setdefault((f["subject"], i), []).append((label, p, styles[(f["team"], f["view"])]))
    rank = {c: i for i, c in enumerate(classes)}
    out = []
    for (subject, i), items in sorted(groups.items(), key=lambda kv: (rank.get(kv[0][0], len(rank)), )):
        first = items[0][1]
        ys = [y for _, p, _ in items for y in (p.get("y") or [])]
        uri = plots.series_plot_uri([(lab, p.get("x"), p.get("y"), st) for lab, p, st in items],
                                    str(first.get("xlabel", "")), str(first.get("ylabel", "")),
                                    title=str(subject), hline=0.0 if _has_negative(ys) else None)
        if uri:
            out.append({"uri": uri, "caption": f"{subject}: {first.get('ylabel', '')} by {first.get('xlabel', '')}",
                        "subject": subject})
    return out


def _finding_renders(result, check: dict) -> list[dict]:
    """The renders a finding is about (its class, each of its teams, its view) as small pictures,
    so "where to look" comes with the picture; empty when the finding has no view or no render."""
    view = check.get("view")
    if not view or not result.renders:
        return []
    teams = [t for t in re.split(r"[|:]", str(check.get("team") or "")) if t]
    out = []
    for cls in _subject_classes(check.get("subject")):
        for t in teams or _ordered(k[1] for k in result.renders):
            img = result.renders.get((cls, t, view))
            if img is not None:
                out.append(picture(img, FINDING_RENDER_PX, alt=f"{cls} {t} {view}"))
    return out


def _finding(check: dict, m, check_id: str) -> dict:
    status = check.get("status", "error")
    evidence = m.evidence if m is not None else {}
    details = {k: check[k] for k in check if k not in ("id",)}
    if m is not None and m.details and "details" not in details:
        details = {**details, "details": m.details}
    roster_level = check.get("subject") == "roster"
    show_images = status != "pass" or roster_level
    threshold = check.get("threshold", m.threshold.to_dict() if m is not None and m.threshold else None)
    score = check.get("score", m.score if m is not None else None)
    return {
        "key": entry_key(check), "subject": str(check.get("subject")), "team": check.get("team"),
        "view": check.get("view"), "status": status, "status_class": status_class(status),
        "value": format_number(check.get("value")), "unit": str(check.get("unit") or ""),
        "accuracy": None if check.get("accuracy") is None else format_number(check.get("accuracy")),
        "accuracy_method": check.get("accuracy_method") or (m.accuracy_method if m is not None else ""),
        "expected": expected_text(threshold), "score": None if score is None else int(round(float(score))),
        "score_band": score_band(score), "reason": str(check.get("reason") or ""),
        "baseline": check.get("baseline"), "details_json": _json(details),
        "images": _evidence_images(check_id, evidence) if show_images else [],
        "roster_plots": ([{"uri": u, "caption": f"roster: {p.get('ylabel', '')} by {p.get('xlabel', '')}"}
                          for p in _plot_slots(evidence) for u in [plots.plot_uri(p)] if u]
                         if roster_level else []),
        "plot_slots": _plot_slots(evidence),
        "needs_action": status in ("fail", "warn", "error", "incomplete"),
    }


def _matrix_table(classes, values, row_label, col_label, lo=None, hi=None, higher_is_worse=False,
                  integer=False) -> dict | None:
    """An HTML table model with shaded cells (alpha 0..0.85 of the cell value between lo and hi)."""
    if not classes or not values:
        return None
    arr = np.array([[np.nan if v is None else float(v) for v in row] for row in values], dtype=float)
    if arr.shape != (len(classes), len(classes)):
        return None
    fin = arr[np.isfinite(arr)]
    if fin.size == 0:
        return None
    lo = float(fin.min()) if lo is None else lo
    hi = float(fin.max()) if hi is None else hi
    span = (hi - lo) or 1.0
    rows = []
    for i, c in enumerate(classes):
        cells = []
        for j in range(len(classes)):
            v = arr[i, j]
            if not np.isfinite(v):
                cells.append({"text": "–", "style": "", "diag": i == j})
                continue
            t = (v - lo) / span
            t = t if higher_is_worse else 1.0 - t
            alpha = round(0.85 * min(1.0, max(0.0, t)), 3)
            cells.append({"text": str(int(v)) if integer else format_number(v),
                          "style": f"background: rgba(214, 39, 40, {alpha})", "diag": i == j})
        rows.append({"name": str(c), "cells": cells})
    return {"classes": [str(c) for c in classes], "rows": rows, "row_label": row_label, "col_label": col_label}


def _span(analyzer, name: str):
    """(poor, good) of an analyzer's named threshold, or (None, None): the shading range of a matrix."""
    th = analyzer.thresholds.get(name) if analyzer is not None else None
    return (float(th.poor), float(th.good)) if th is not None else (None, None)


def _silhouette_extras(result, findings) -> dict:
    roster = next((f for f in findings if f["subject"] == "roster"), None)
    out: dict = {"pair": None, "confusion": None, "distance": None, "sheet": None}
    if roster is not None:
        m = roster["_m"]
        d = m.details if m is not None else {}
        pair = d.get("most_confusable_pair")
        if pair:
            out["pair"] = {"classes": [str(c) for c in pair.get("classes", [])],
                           "distance": format_number(pair.get("distance")), "view": pair.get("view"),
                           "size_px": pair.get("size_px"), "images": roster["images"]}
        cm = d.get("confusion_matrix") or {}
        if cm.get("counts"):
            cls = cm.get("classes", [])
            counts = cm["counts"]
            # shade off-diagonal confusions red by count; the diagonal (correct) stays white
            vals = [[(None if i == j else v) for j, v in enumerate(row)] for i, row in enumerate(counts)]
            tab = _matrix_table(cls, vals, "true class", "identified as", lo=0.0,
                                hi=float(max(1, max((max(r) for r in counts), default=1))),
                                higher_is_worse=True, integer=True)
            if tab:
                for i, row in enumerate(tab["rows"]):
                    row["cells"][i] = {"text": str(counts[i][i]), "style": "", "diag": True}
                tab["size_px"] = cm.get("size_px")
            out["confusion"] = tab
        dm = d.get("distance_matrix") or {}
        if dm.get("values"):
            poor, good = _span(result.analyzers.get("silhouette_distinctiveness"), "margin")
            vals = [[(None if i == j else v) for j, v in enumerate(row)] for i, row in enumerate(dm["values"])]
            out["distance"] = _matrix_table(dm.get("classes", []), vals, "class", "class",
                                            lo=poor if poor is not None else 0.0, hi=good)
            if out["distance"]:
                out["distance"]["size_px"] = dm.get("size_px")
    # the sheet: every class × view, the largest size shown big, smaller ones at their true size
    if result.silhouettes:
        classes = _ordered(k[0] for k in result.silhouettes)
        views = _ordered(k[1] for k in result.silhouettes)
        sizes = sorted({int(k[2]) for k in result.silhouettes}, reverse=True)
        rows = []
        for c in classes:
            cells = []
            for v in views:
                imgs = []
                for s in sizes:
                    m = result.silhouettes.get((c, v, s))
                    if m is None:
                        continue
                    imgs.append({"uri": plots.image_uri(~np.asarray(m, bool), max_px=SILHOUETTE_PX),
                                 "size": s, "alt": f"{c} {v} {s} px"})
                cells.append(imgs)
            rows.append({"name": str(c), "cells": cells})
        out["sheet"] = {"views": [str(v) for v in views], "sizes": sizes, "rows": rows}
    return out


def _team_extras(result, findings) -> dict:
    out: dict = {"closest": None, "previews": [], "thumbnails": None}
    roster = next((f for f in findings if f["subject"] == "roster"), None)
    if roster is not None and roster["_m"] is not None:
        d = roster["_m"].details
        if d.get("matrix") and d.get("classes"):
            poor, good = _span(result.analyzers.get("team_separation"), "delta_e")
            tab = _matrix_table(d["classes"], d["matrix"], f"{d.get('rows', 'warm')} class",
                                f"{d.get('cols', 'cool')} class", lo=poor if poor is not None else 0.0, hi=good)
            if tab:
                tab["closest"] = ", ".join(f"{k} {format_number(v) if k == 'delta_e' else v}"
                                           for k, v in (d.get("closest_pair") or {}).items())
            out["closest"] = tab
    for name, imgs in result.previews.items():
        if imgs:
            out["previews"].append({"name": str(name), "grid": _image_grid(imgs, PREVIEW_PX, RENDER_MIN_PX)})
    out["compare"] = _preview_compare(result)
    if result.thumbnails:
        out["thumbnails"] = _image_grid(result.thumbnails, None)
        out["thumbnails"]["height_px"] = max(int(np.asarray(v).shape[0]) for v in result.thumbnails.values())
    return out


def _preview_compare(result) -> dict | None:
    """One row per class, one column per way of seeing (as rendered, each preview): the teams of the
    first view side by side, so a colour-blind or value-only read is compared at a glance."""
    sources = [("as rendered", result.renders)] + [(str(k), v) for k, v in result.previews.items() if v]
    if len(sources) < 2 or not any(v for _, v in sources):
        return None
    keys = [k for _, imgs in sources for k in imgs]
    view = keys[0][2]
    classes = _ordered(k[0] for k in keys if k[2] == view)
    teams = _ordered(k[1] for k in keys if k[2] == view)
    rows = []
    for c in classes:
        cells = []
        for name, imgs in sources:
            cells.append([picture(imgs[(c, t, view)], COMPARE_PX, alt=f"{c} {t} {view}, {name}")
                          for t in teams if (c, t, view) in imgs])
        rows.append({"name": str(c), "cells": cells})
    return {"view": str(view), "teams": [str(t) for t in teams], "cols": [n for n, _ in sources], "rows": rows}


def _image_grid(images: dict, max_px, min_px: int = 0) -> dict:
    """(class, team, view) -> image as rows per class, columns per (team, view)."""
    classes = _ordered(k[0] for k in images)
    cols = _ordered((k[1], k[2]) for k in images)
    rows = []
    for c in classes:
        cells = []
        for t, v in cols:
            img = images.get((c, t, v))
            cells.append(None if img is None else picture(img, max_px, min_px, alt=f"{c} {t} {v}"))
        rows.append({"name": str(c), "cells": cells})
    return {"cols": [{"team": str(t), "view": str(v)} for t, v in cols], "rows": rows}


def _sections(result, ids, by_id, classes) -> list[dict]:
    index: dict = {}
    for m in result.measurements:
        index.setdefault(m.key, []).append(m)
    sections = []
    for cid in ids:
        a = result.analyzers.get(cid)
        findings = []
        for c in by_id.get(cid, []):
            m = _measurement_for(index, c)
            f = _finding(c, m, cid)
            f["_m"] = m
            f["renders"] = _finding_renders(result, c) if f["needs_action"] else []
            findings.append(f)
        class_plots = _class_plots(cid, findings, classes)
        findings.sort(key=lambda f: -STATUS_RANK.get(f["status"], 1))      # stable: report order within a status
        sec = {"id": cid, "anchor": "check-" + anchor(cid),
               "title": _title(a, cid, any(f["status"] in ("fail", "error") for f in findings)),
               "explanation": a.explanation if a is not None else "",
               "thresholds": [{"name": k, "expected": expected_text(t)} for k, t in (a.thresholds.items() if a else [])],
               "findings": findings, "acting": [f for f in findings if f["needs_action"]],
               "passing": [f for f in findings if not f["needs_action"]],
               "class_plots": class_plots,
               "roster_findings": [f for f in findings if f["subject"] == "roster"],
               "silhouette": _silhouette_extras(result, findings) if cid == "silhouette_distinctiveness" else None,
               "team": _team_extras(result, findings) if cid == "team_separation" else None}
        for f in findings:
            del f["_m"]
        sections.append(sec)
    return sections


def build_context(result: AuditResult) -> dict:
    """Everything the template shows, as plain strings, numbers, lists and dicts (no numpy)."""
    report = result.report
    checks = report.get("checks", [])
    ids = _check_ids(result)
    by_id: dict = {}
    for c in checks:
        by_id.setdefault(c.get("id"), []).append(c)
    classes = _classes(result)
    timings = report.get("timings") or {}
    check_rows = _verdict_rows(result, ids, by_id)
    return {
        "check_rows": check_rows, "headline": headline(check_rows),
        "csp": CSP,
        "roster_name": str(report.get("roster") or "roster"), "roster_path": _roster_path(report),
        "schema": report.get("schema", ""), "status": report.get("status", "error"),
        "status_class": status_class(report.get("status", "error")),
        "overall_counts": [(s, n) for s, n in _counts(checks).items() if n],
        "baseline_counts": _baseline_counts(checks),
        "baseline_removed": len(report.get("baseline_removed") or []),
        "check_ids": ids,
        "class_rows": _class_rows(result, ids, by_id, classes),
        "renders": _image_grid(result.renders, RENDER_PX, RENDER_MIN_PX) if result.renders else None,
        "sections": _sections(result, ids, by_id, classes),
        "timings": [(str(k), format_number(v)) for k, v in timings.items()] if isinstance(timings, dict) else [],
        "settings_json": _json(report.get("settings", {})) if report.get("settings") else "",
    }


def _environment() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)), autoescape=True,
                              undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                              keep_trailing_newline=True)


def render_html(result: AuditResult) -> str:
    """The self-contained HTML report of an audit (module docstring); deterministic for the same input."""
    return _environment().get_template(TEMPLATE).render(**build_context(result))
