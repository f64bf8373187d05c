"""The HTML report art leads read: `render_html(result) -> str`, one self-contained page.

Lighthouse style (ARCHITECTURE.md): the verdict first — the overall status, then per check id a
score gauge (mean of its findings' 0–100 scores, base.Threshold.score) with pass/warn/fail/
incomplete/error counts, then per class its status on every check — then the renders, and the
evidence an art lead needs to act, one section per check: the analyzer's explanation and thresholds,
the evidence of its roster-level finding (e.g. a silhouette sheet, a matrix, previews), its plots by
class, and what each failing finding measured, what was expected (the threshold) and where to look
(its reason), with its renders and its own evidence. Evidence is drawn by kind
(readkit.analyzers.evidence, readkit.report.evidence_html), so no check id is named here.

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

from readkit.analyzers.base import STATUS_RANK, STATUSES, finding_key, score_band, worst_status
from readkit.analyzers.evidence import ImageGrid, Picture, PlotSeries
from readkit.audit.result import AuditResult
from readkit.report import evidence_html, plots
from readkit.report.evidence_html import format_number, picture

TEMPLATE_DIR = Path(__file__).parent / "templates"
TEMPLATE = "report.html.j2"
CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"

RENDER_PX = 128        # longest side of a render in the grid (smaller ones enlarged by whole factors)
FINDING_RENDER_PX = 160  # the renders shown with a finding that needs attention


# --------------------------------------------------------------------------------------------------
# small formatting helpers
# --------------------------------------------------------------------------------------------------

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
    """Roster order (the report's settings, then the renders), then any other class in report order."""
    names = [*(result.report.get("settings") or {}).get("classes", []), *(k[0] for k in result.renders)]
    for c in result.report.get("checks", []):
        names.extend(_subject_classes(c.get("subject")))
    return _ordered(names)


def _class_rows(result, ids, by_id, classes) -> list[dict]:
    diagnostics = result.report.get("diagnostics") or []
    rows = []
    for cls in classes:
        cells = []
        for cid in ids:
            mine = [c for c in by_id.get(cid, []) if cls in _subject_classes(c.get("subject"))]
            counts = _counts(mine)
            cells.append({"id": cid, "status": worst_status(c.get("status", "error") for c in mine),
                          "counts": ", ".join(f"{n} {s}" for s, n in counts.items() if n)})
        notes = [{"severity": str(d.get("severity")), "message": str(d.get("message"))} for d in diagnostics
                 if str(d.get("subject", "")).split("::")[0] == cls]
        notes.sort(key=lambda d: d["severity"] != "warning")       # warnings first, then information
        rows.append({"name": cls, "cells": cells, "diagnostics": notes,
                     "status": worst_status(c["status"] for c in cells if c["status"])})
    return rows


# --------------------------------------------------------------------------------------------------
# evidence
# --------------------------------------------------------------------------------------------------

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


def _class_plots(findings: list[dict], classes: list[str]) -> list[dict]:
    """One figure per subject and position among its findings' PlotSeries, overlaying that subject's
    findings (label: team view), subjects in roster order (`classes`, then any other subject in
    report order). The threshold line is drawn when the overlaid series agree on one."""
    styles = _line_styles(findings)
    groups: dict = {}
    for f in findings:
        for i, e in enumerate(f["series"]):
            label = " ".join(str(x) for x in (f["team"], f["view"]) if x) or f["subject"]
            groups.setdefault((f["subject"], i), []).append((label, e, styles[(f["team"], f["view"])]))
    rank = {c: i for i, c in enumerate(classes)}
    out = []
    for (subject, i), items in sorted(groups.items(), key=lambda kv: (rank.get(kv[0][0], len(rank)), )):
        first = items[0][1]
        ys = [y for _, e, _ in items for y in e.y]
        agreed = {e.threshold for _, e, _ in items}
        threshold = agreed.pop() if len(agreed) == 1 else None
        uri = plots.series_plot_uri([(lab, list(e.x), list(e.y), st) for lab, e, st in items],
                                    str(first.xlabel), str(first.ylabel), title=str(subject),
                                    hline=0.0 if _has_negative(ys) else None, threshold=threshold)
        if uri:
            out.append({"uri": uri, "caption": evidence_html.plot_caption(subject, first, threshold),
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


def _models(evidence) -> list[dict]:
    return [b for b in map(evidence_html.render, evidence) if b]


def _finding(check: dict, m) -> dict:
    """A report entry for the template. Its evidence: the plot series (overlaid per class by the
    section; a roster finding's are drawn with the section's roster evidence) and, when it needs
    action, its pictures (beside its renders) and its other evidence."""
    status = check.get("status", "error")
    evidence = m.evidence if m is not None else []
    details = {k: check[k] for k in check if k not in ("id",)}
    if m is not None and m.details and "details" not in details:
        details = {**details, "details": m.details}
    roster_level = check.get("subject") == "roster"
    needs_action = status in ("fail", "warn", "error", "incomplete")
    shown = [e for e in evidence if not isinstance(e, PlotSeries)] if needs_action and not roster_level else []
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
        "pictures": _models(e for e in shown if isinstance(e, Picture)),
        "blocks": _models(e for e in shown if not isinstance(e, Picture)),
        "series": [] if roster_level else [e for e in evidence if isinstance(e, PlotSeries)],
        "roster_evidence": evidence if roster_level else [],
        "needs_action": needs_action,
    }


def _sections(result, ids, by_id, classes) -> list[dict]:
    index: dict = {}
    for m in result.measurements:
        index.setdefault(m.key, []).append(m)
    sections = []
    for cid in ids:
        a = result.analyzers.get(cid)
        findings = []
        for c in by_id.get(cid, []):
            f = _finding(c, _measurement_for(index, c))
            f["renders"] = _finding_renders(result, c) if f["needs_action"] else []
            findings.append(f)
        roster_blocks = _models(e for f in findings for e in f.pop("roster_evidence"))
        class_plots = _class_plots(findings, classes)
        for f in findings:
            del f["series"]
        findings.sort(key=lambda f: -STATUS_RANK.get(f["status"], 1))      # stable: report order within a status
        sections.append({
            "id": cid, "anchor": "check-" + anchor(cid),
            "title": _title(a, cid, any(f["status"] in ("fail", "error") for f in findings)),
            "explanation": a.explanation if a is not None else "",
            "thresholds": [{"name": k, "expected": expected_text(t)} for k, t in (a.thresholds.items() if a else [])],
            "roster_blocks": roster_blocks, "class_plots": class_plots, "findings": findings,
            "acting": [f for f in findings if f["needs_action"]],
            "passing": [f for f in findings if not f["needs_action"]]})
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
        "renders": (evidence_html.grid_model(ImageGrid.by_class(result.renders, "Renders per class and team",
                                                                max_px=RENDER_PX))
                    if result.renders else None),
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
