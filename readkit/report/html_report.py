"""The HTML report art leads read: `render_html(result) -> str`, one self-contained page.

The first screen answers "what do I fix?": the overall verdict; then **Fix these first** — the
failing findings grouped by root cause (readkit.report.fix_first: one group per class, or class
pair, and problem across its views and teams), most severe first, each one plain sentence with its
key picture and the fix hint; then what could not be audited, in its own group; then the per-check
table. Below: the classes, the lineup at gameplay size, the renders, and one collapsible section per
check whose cards say, in this order, what was measured in plain words (readkit.report.plain), the
pictures, the advice, and the numbers (value, unit, threshold, accuracy and its method) behind a
"numbers" disclosure.

A check's ring shows the share of its findings that pass and takes the colour of its status
(readkit.report.summary), so it never reads green beside FAIL. A check's title uses its failure
wording only when its own findings fail, and the analyzer's failure title only when the metric
that title speaks of (its first) is among them; an error elsewhere never changes it. The roster's
notes (per class and check, per check) are shown beside the failure they explain; a check whose note
for the class starts "side effect" does not head that class's fix-first group.

Evidence is drawn by kind (readkit.analyzers.evidence, readkit.report.evidence_html), so no check id
is named here. The page has no script and no external resource: images are data URIs (WebP for
renders, PNG where exact pixels matter), CSS is inline, a Content-Security-Policy meta forbids
anything else; enlargements are <details> (no script). Every name from the roster goes through
jinja2's autoescape. The same AuditResult gives the same string (no clock; only timings are shown).
"""
from __future__ import annotations

import html
import json
import math
import re
from pathlib import Path

import jinja2
from markupsafe import Markup
import numpy as np

from readkit.analyzers.base import STATUS_RANK, STATUSES, finding_key, score_band, worst_status  # noqa: F401
from readkit.analyzers.evidence import ImageGrid, Overlay, Picture, PictureRow, PlotSeries
from readkit.audit.result import AuditResult
from readkit.report import evidence_html, fix_first, item_page, lineup, plain, plots
from readkit.report.evidence_html import format_number, picture
from readkit.report.history import trends
from readkit.report.summary import summarize

TEMPLATE_DIR = Path(__file__).parent / "templates"
TEMPLATE = "report.html.j2"
CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"

RENDER_PX = 128          # longest side of a render in the grid (opens larger on click)
FINDING_RENDER_PX = 128  # the renders shown with a finding that needs attention
KEY_PICTURE_PX = 112     # a fix-first group's pictures
CARD_PLOT_IN = (3.3, 2.0)   # a finding's own plot: 264 × 160 CSS px
FAIL_LINE = {"color": "#c5221f", "width": 2.0}
SIDE_EFFECT = "side effect"   # a roster note starting so: a failure that follows from another of the class's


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
    return json.dumps(obj, ensure_ascii=False, default=default)      # one line: the <pre> wraps it


def _pre_text(text: str) -> Markup:
    """Text for a <pre>'s content, escaped for element content only (& < >): quotes need no escape
    there, and a finding's JSON is mostly quotes (autoescape's &#34; made it 40 % larger)."""
    return Markup(html.escape(text, quote=False))


DETAILS_JSON_MAX = 2500    # characters of a finding's details shown on the page; longer ones (whole
#                            matrices, per-view tables) are left to report.json, under the finding's key


def _details_text(details) -> Markup | str:
    """A finding's details as one line of JSON for its "all of it" disclosure, or "" (the page then
    points at report.json) when longer than DETAILS_JSON_MAX: they are numbers for a tool, not a person."""
    text = _json(details)
    return _pre_text(text) if len(text) <= DETAILS_JSON_MAX else ""


def _roster_path(report: dict) -> str | None:
    """The roster file as the report gives it (relative; never resolved here)."""
    return str(report["roster_file"]) if report.get("roster_file") else None


def _baseline_counts(checks: list[dict]) -> list[tuple[str, int]]:
    """(mark, count) for findings marked against a baseline (new, fixed, unchanged), in that order."""
    marks = [c["baseline"] for c in checks if c.get("baseline")]
    order = _ordered(["new", "fixed", "unchanged", *marks])
    return [(m, marks.count(m)) for m in order if marks.count(m)]


_subject_classes = fix_first.subject_classes


def _ordered(items) -> list:
    return list(dict.fromkeys(items))


# --------------------------------------------------------------------------------------------------
# notes (the roster's own words: [notes] per check, [classes.<c>] notes per class and check)
# --------------------------------------------------------------------------------------------------

def _notes(report: dict) -> dict:
    return (report.get("settings") or {}).get("notes") or {}


def notes_for(notes: dict, classes, check_id: str | None) -> list[str]:
    """The roster's notes about these classes on this check (and about the check roster-wide)."""
    out = []
    for cls in classes:
        own = (notes.get("classes") or {}).get(cls) or {}
        for k in ("*", check_id):
            if k and own.get(k):
                out.append(f"{cls}: {own[k]}" if k == "*" or len(classes) > 1 else str(own[k]))
    if check_id and (notes.get("roster") or {}).get(check_id):
        out.append(str(notes["roster"][check_id]))
    return _ordered(out)


# --------------------------------------------------------------------------------------------------
# the verdict
# --------------------------------------------------------------------------------------------------

def _check_ids(result: AuditResult) -> list[str]:
    """Analyzer (registry) order first, then any other id found in the report, in report order."""
    from_checks = [c.get("id") for c in result.report.get("checks", [])]
    return _ordered([*result.analyzers.keys(), *from_checks])


def _counts(checks: list[dict]) -> dict[str, int]:
    return summarize(checks)["counts"]


def ring(summary: dict) -> dict:
    """Numbers for the inline SVG ring (summary module docstring): circle of circumference 100,
    arc length = the share of passing findings, colour = the check's status."""
    score = summary.get("score")
    return {"score": None if score is None else int(math.floor(score + 1e-9)),
            "arc": 0.0 if score is None else round(max(0.0, min(100.0, score)), 1),
            "status": status_class(summary.get("status")) if summary.get("status") else "none"}


def check_title(analyzer, check_id: str, findings: list[dict]) -> str:
    """The analyzer's title; its failure wording only when its own findings fail (module docstring)."""
    if analyzer is None:
        return check_id
    failing = {c.get("metric") for c in findings if c.get("status") == "fail"}
    if not failing:
        return analyzer.title
    primary = next(iter(analyzer.metrics), None)
    if primary in failing or failing <= {None}:
        return analyzer.failure_title
    words = [analyzer.metrics[m].description or m for m in analyzer.metrics if m in failing]
    return f"{analyzer.title} — except on {', '.join(words)}"


def _verdict_rows(result, ids, by_id, notes, history) -> list[dict]:
    series = trends(history) if history else {}
    rows = []
    for cid in ids:
        checks = by_id.get(cid, [])
        summary = summarize(checks)
        a = result.analyzers.get(cid)
        trend = trend_points(series.get(cid) or [])
        rows.append({"id": cid, "anchor": "check-" + anchor(cid), "n": len(checks),
                     "title": check_title(a, cid, checks), "label": a.label if a is not None else cid,
                     "status": summary["status"], "ring": ring(summary),
                     "counts": [(s, n) for s, n in summary["counts"].items() if n],
                     "notes": notes_for(notes, [], cid), "trend": trend,
                     "trend_last": None if not trend else format_number(series[cid][-1])})
    return rows


TREND_W, TREND_H = 80, 20      # the trend line's SVG box (CSS px)


def trend_points(scores: list) -> str | None:
    """SVG polyline points of a check's score (0–100, y up) over the runs, evenly spaced, gaps (a
    run without the check) skipped; None for fewer than two scored runs."""
    pts = [(i, float(v)) for i, v in enumerate(scores) if isinstance(v, (int, float))]
    if len(pts) < 2:
        return None
    n = max(len(scores) - 1, 1)
    return " ".join(f"{2 + i * (TREND_W - 4) / n:.1f},{TREND_H - 2 - v / 100 * (TREND_H - 4):.1f}" for i, v in pts)


def headline(check_rows: list[dict], n_groups: int | None = None) -> str:
    """One sentence under the verdict: how many problems to fix, and how many checks fail, warn,
    are incomplete or pass."""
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
    lead = ""
    if n_groups:
        lead = f"{n_groups} problem{'s' if n_groups != 1 else ''} to fix. "
    return lead + f"{n} check{'s' if n != 1 else ''}: " + ", ".join(parts) + "."


def _classes(result) -> list[str]:
    """Roster order (the report's settings, then the renders), then any other class in report order."""
    names = [*(result.report.get("settings") or {}).get("classes", []), *(k[0] for k in result.renders)]
    for c in result.report.get("checks", []):
        names.extend(_subject_classes(c.get("subject")))
    return _ordered(names)


def _class_rows(result, ids, by_id, classes, notes) -> list[dict]:
    diagnostics = result.report.get("diagnostics") or []
    rows = []
    for cls in classes:
        cells = []
        for cid in ids:
            mine = [c for c in by_id.get(cid, []) if cls in _subject_classes(c.get("subject"))]
            counts = _counts(mine)
            cells.append({"id": cid, "status": worst_status(c.get("status", "error") for c in mine),
                          "counts": ", ".join(f"{n} {s}" for s, n in counts.items() if n)})
        diag = [{"severity": str(d.get("severity")), "message": str(d.get("message"))} for d in diagnostics
                if str(d.get("subject", "")).split("::")[0] == cls]
        diag.sort(key=lambda d: d["severity"] != "warning")       # warnings first, then information
        own = (notes.get("classes") or {}).get(cls) or {}
        rows.append({"name": cls, "cells": cells, "diagnostics": diag,
                     "notes": [f"{k}: {v}" if k != "*" else v for k, v in own.items()],
                     "status": worst_status(c["status"] for c in cells if c["status"])})
    return rows


# --------------------------------------------------------------------------------------------------
# evidence
# --------------------------------------------------------------------------------------------------

def _has_negative(ys) -> bool:
    return any(isinstance(y, (int, float)) and math.isfinite(y) and y < 0 for y in ys)


TEAM_LINE_COLOURS = {"red": "#e8908f", "blu": "#7fa8cc", "blue": "#7fa8cc"}   # passing lines: light team tints
VIEW_LINE_STYLES = (("-", "o"), ("--", "s"), (":", "^"), ("-.", "D"))


def _line_styles(findings: list[dict]) -> dict:
    """(team, view) -> style: RED light red and BLU light blue (other teams take the remaining colours
    in turn), one dash pattern and marker per view, the same on every plot of the page; a failing
    finding's line is drawn thick in the fail colour instead (`_style`)."""
    teams = _ordered(f["team"] for f in findings)
    views = _ordered(f["view"] for f in findings)
    spare = [c for c in plots.LINE_COLOURS if c not in ("#d62728", "#1f77b4")]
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


def _style(f: dict, styles: dict) -> dict:
    base = styles[(f["team"], f["view"])]
    return {**base, **FAIL_LINE} if f["status"] == "fail" else base


def _graded(e: PlotSeries, threshold: dict | None) -> dict:
    """good/poor lines for a plot whose y is the graded value: when the series' own threshold line is
    the finding's good point, both threshold points are drawn (with their bands)."""
    if e.threshold is None or not threshold or threshold.get("good") is None:
        return {"threshold": e.threshold}
    if math.isclose(float(e.threshold), float(threshold["good"]), rel_tol=1e-9, abs_tol=1e-12):
        return {"good": threshold["good"], "poor": threshold["poor"]}
    return {"threshold": e.threshold}


def _spans(e: PlotSeries) -> list:
    return list(getattr(e, "spans", ()) or ())


def _class_plots(findings: list[dict], classes: list[str]) -> list[dict]:
    """One figure per subject that warns (or is incomplete) and position among its findings'
    PlotSeries, overlaying that subject's findings (label: team view), subjects in roster order. The
    good and poor thresholds are drawn when the overlaid series agree on one. A failing subject's
    findings have a plot each in their card instead, and a subject whose findings all pass has none:
    nothing to act on, and the page stays within its size budget."""
    styles = _line_styles(findings)
    failing = {f["subject"] for f in findings if f["status"] == "fail"}
    acting = {f["subject"] for f in findings if f["needs_action"]} - failing
    groups: dict = {}
    for f in findings:
        if f["subject"] not in acting:
            continue
        for i, e in enumerate(f["series"]):
            label = " ".join(str(x) for x in (plain.team_label(f["team"]) if f["team"] else None, f["view"]) if x)
            groups.setdefault((f["subject"], i), []).append((label or f["subject"], e, _style(f, styles), f))
    rank = {c: i for i, c in enumerate(classes)}
    out = []
    for (subject, i), items in sorted(groups.items(), key=lambda kv: (rank.get(kv[0][0], len(rank)), kv[0][1])):
        first, f0 = items[0][1], items[0][3]
        ys = [y for _, e, _, _ in items for y in e.y]
        agreed = {e.threshold for _, e, _, _ in items}
        graded = _graded(first, f0["threshold"]) if len(agreed) == 1 else {}
        model = plots.series_plot([(lab, list(e.x), list(e.y), st) for lab, e, st, _ in items],
                                  str(first.xlabel), str(first.ylabel), title=str(subject),
                                  hline=0.0 if _has_negative(ys) else None, spans=_spans(first), **graded)
        if model:
            failing = sum(1 for *_, f in items if f["status"] == "fail")
            out.append({**model, "caption": _plot_caption(subject, first, graded, failing),
                        "subject": subject, "failing": failing})
    return out


def _plot_caption(subject, e: PlotSeries, graded: dict, failing: int = 0) -> str:
    tail = ""
    if "good" in graded:
        tail = (f"; green dashed line: pass ({format_number(graded['good'])}), red dashed line: fail "
                f"({format_number(graded['poor'])})")
    elif graded.get("threshold") is not None:
        tail = f"; dashed red line: threshold {format_number(graded['threshold'])}"
    bad = f"; thick red: the {failing} failing line{'s' if failing != 1 else ''}" if failing else ""
    bands = f"; dotted lines divide {', '.join(s[2] for s in _spans(e))}" if _spans(e) else ""
    return f"{subject}: {e.ylabel} by {e.xlabel}{tail}{bad}{bands}"


def _finding_plots(f: dict, always: bool = False) -> list[dict]:
    """A failing finding's own plot (its first series; every series with `always`), its thresholds
    drawn, in the fail colour when it fails."""
    out = []
    for e in f["series"] if always else (f["series"][:1] if f["status"] == "fail" else []):
        graded = _graded(e, f["threshold"])
        style = {**FAIL_LINE} if f["status"] == "fail" else {"color": "#1f77b4"}
        model = plots.series_plot([("", list(e.x), list(e.y), {**style, "marker": "o"})], str(e.xlabel),
                                  str(e.ylabel), hline=0.0 if _has_negative(e.y) else None,
                                  spans=_spans(e), size_in=CARD_PLOT_IN, **graded)
        if model:
            out.append({**model, "caption": _plot_caption(f["where"], e, graded)})
    return out


def _finding_renders(result, check: dict, px: int = FINDING_RENDER_PX) -> list[dict]:
    """The renders a finding is about (its class, each of its teams, its view) as small pictures,
    so "where to look" comes with the picture; empty when the finding has no view or no render."""
    view = check.get("view")
    if not view or not result.renders:
        return []
    teams = plain.team_names(check.get("team"))
    out = []
    for cls in _subject_classes(check.get("subject")):
        for t in teams or _ordered(k[1] for k in result.renders):
            img = result.renders.get((cls, t, view))
            if img is not None:
                out.append(picture(img, px, alt=f"{cls} {t} {view}"))
    return out


def _models(evidence) -> list[dict]:
    return [b for b in map(evidence_html.render, evidence) if b]


def _first_picture(evidence) -> Picture | Overlay | None:
    """A finding's key picture: its overlay (regions on the character) if it has one, else its first picture."""
    for e in evidence:
        if isinstance(e, Overlay):
            return e
    for e in evidence:
        if isinstance(e, Picture):
            return e
        if isinstance(e, PictureRow) and e.pictures:
            return e.pictures[-1]            # a row ends with its comparison (e.g. the overlay)
    return None


def _card_order(c: dict) -> tuple:
    """Worst first within a card: status, then how far beyond its threshold (fix_first.severity_score)."""
    return (-STATUS_RANK.get(c.get("status"), 1), fix_first.severity_score(c) if c.get("status") != "pass" else 101)


def _leads(checks: list[dict]) -> set:
    """Keys of the finding that opens each subject's card (the worst that needs action)."""
    by_subject: dict = {}
    for c in checks:
        if c.get("status") in ("fail", "warn", "error", "incomplete"):
            by_subject.setdefault(c.get("subject"), []).append(c)
    return {entry_key(min(cs, key=_card_order)) for cs in by_subject.values()}


def _finding(check: dict, m, analyzer, pictures: bool = True) -> dict:
    """A report entry for the template: where, its plain sentence, its advice, its evidence (the plot
    series, drawn by the section; a roster finding's evidence opens the section; pictures and other
    evidence shown when it needs action) and its numbers."""
    status = check.get("status", "error")
    evidence = m.evidence if m is not None else []
    details = {k: check[k] for k in check if k not in ("id",)}
    if m is not None and m.details and "details" not in details:
        details = {**details, "details": m.details}
    roster_level = check.get("subject") == "roster"
    needs_action = status in ("fail", "warn", "error", "incomplete")
    shown = [e for e in evidence if not isinstance(e, PlotSeries)] if needs_action and not roster_level else []
    if not pictures:          # a warning deep in a card: its table, not its pictures (page size)
        shown = [e for e in shown if not isinstance(e, (Picture, PictureRow, Overlay))]
    threshold = check.get("threshold", m.threshold.to_dict() if m is not None and m.threshold else None)
    score = check.get("score", m.score if m is not None else None)
    return {
        "key": entry_key(check), "subject": str(check.get("subject")), "team": check.get("team"),
        "view": check.get("view"), "status": status, "status_class": status_class(status),
        "where": plain.where(check), "sentence": plain.sentence(check, analyzer), "advice": plain.advice(check),
        "value": format_number(check.get("value")), "unit": str(check.get("unit") or ""),
        "accuracy": None if check.get("accuracy") is None else format_number(check.get("accuracy")),
        "accuracy_method": check.get("accuracy_method") or (m.accuracy_method if m is not None else ""),
        "threshold": threshold, "expected": expected_text(threshold),
        "score": None if score is None else int(round(float(score))),
        "reason": str(check.get("reason") or ""), "metric": check.get("metric"),
        "baseline": check.get("baseline"), "details_json": _details_text(details) if needs_action and pictures else "",
        "pictures": _models(e for e in shown if isinstance(e, (Picture, Overlay))),
        "blocks": _models(e for e in shown if not isinstance(e, (Picture, Overlay))),
        "series": [] if roster_level else [e for e in evidence if isinstance(e, PlotSeries)],
        "roster_evidence": evidence if roster_level else [],
        "key_picture": _first_picture(evidence),
        "needs_action": needs_action,
    }


def _cards(findings: list[dict], classes: list[str], notes: dict, check_id: str) -> list[dict]:
    """The findings that need attention, one card per subject: its worst finding open, the others
    behind one disclosure each (their sentence as the summary)."""
    by_subject: dict = {}
    for f in findings:
        if f["needs_action"]:
            by_subject.setdefault(f["subject"], []).append(f)
    rank = {c: i for i, c in enumerate(classes)}
    cards = []
    for subject, fs in by_subject.items():
        fs.sort(key=_card_order)
        cards.append({"subject": subject, "label": plain.subject_label(subject), "anchor": anchor(f"{check_id}-{subject}"),
                      "status": fs[0]["status"], "first": fs[0], "rest": fs[1:],
                      "notes": notes_for(notes, _subject_classes(subject), check_id),
                      "counts": [(s, n) for s, n in _counts(fs).items() if n]})
    cards.sort(key=lambda c: (-STATUS_RANK.get(c["status"], 1),
                              min([rank.get(x, len(rank)) for x in _subject_classes(c["subject"])] or [-1])))
    return cards


def _roster_models(f: dict, evidence) -> list[dict]:
    """A roster finding's evidence, its plots drawn like a finding's own (thresholds, fail colour)."""
    out = []
    for e in evidence:
        if isinstance(e, PlotSeries):
            out += [{"kind": "plot", **p} for p in _finding_plots({**f, "series": [e], "status": f["status"]},
                                                                  always=True)]
        else:
            out += _models([e])
    return out


def _sections(result, ids, by_id, classes, notes, rows) -> list[dict]:
    index: dict = {}
    for m in result.measurements:
        index.setdefault(m.key, []).append(m)
    sections, found = [], {}
    for cid, row in zip(ids, rows):
        a = result.analyzers.get(cid)
        findings = []
        leads = _leads(by_id.get(cid, []))
        for c in by_id.get(cid, []):
            f = _finding(c, _measurement_for(index, c), a,
                         pictures=c.get("status") in ("fail", "error") or entry_key(c) in leads)
            found[f["key"]] = f
            f["renders"], f["plots"] = [], []
            if f["needs_action"]:
                f["renders"] = _finding_renders(result, c)
                f["plots"] = _finding_plots(f)
            findings.append(f)
        roster_blocks = [b for f in findings for b in _roster_models(f, f.pop("roster_evidence"))]
        class_plots = _class_plots(findings, classes)
        for f in findings:
            del f["series"]
        findings.sort(key=lambda f: -STATUS_RANK.get(f["status"], 1))      # stable: report order within a status
        acting = [f for f in findings if f["needs_action"]]
        sections.append({
            "id": cid, "anchor": row["anchor"], "title": row["title"], "row": row,
            "open": row["status"] in ("fail", "error", "warn", "incomplete"),
            "explanation": a.explanation if a is not None else "",
            "thresholds": [{"name": k, "expected": expected_text(t),
                            "description": a.metrics[k].description} for k, t in (a.thresholds.items() if a else [])],
            "notes": row["notes"], "roster_blocks": roster_blocks, "class_plots": class_plots,
            "findings": findings, "acting": acting, "cards": _cards(acting, classes, notes, cid),
            "passing": [f for f in findings if not f["needs_action"]]})
    return sections, found


# --------------------------------------------------------------------------------------------------
# fix these first
# --------------------------------------------------------------------------------------------------

def _key_pictures(result, f: dict) -> list[dict]:
    """A group's key picture: the worst finding's renders (one per team) and its first evidence picture."""
    out = [dict(p) for p in f.get("renders") or []][:2]
    for p in out:
        p["w"], p["h"] = _fit(p["w"], p["h"], KEY_PICTURE_PX)
    e = f.get("key_picture")
    if isinstance(e, Overlay):
        model = evidence_html.render(e)
        if model:
            out = [model]                      # the overlay is the render, annotated: at its size, to read its labels
    elif e is not None:
        try:
            out.append(picture(e.image, KEY_PICTURE_PX, min_px=KEY_PICTURE_PX // 2, alt=str(e.caption)))
        except ValueError:
            pass
    return out


def _fit(w: int, h: int, px: int) -> tuple[int, int]:
    k = min(1.0, px / max(w, h, 1))
    return max(1, round(w * k)), max(1, round(h * k))


def _fix_groups(result, checks, classes, found, rows_by_id, notes, causes=fix_first.root_causes) -> list[dict]:
    out = []
    for rank, g in enumerate(causes(checks, classes), start=1):
        # a check the roster's own notes call a side effect of this class's problem does not head it
        g.parts.sort(key=lambda p: any(n.lower().startswith(SIDE_EFFECT)
                                       for n in notes_for(notes, list(g.classes), p.check_id)))
        head = g.parts[0]
        worst = found.get(entry_key(head.worst)) or {}
        row = rows_by_id.get(head.check_id, {})
        a = result.analyzers.get(head.check_id)
        also = [{"title": check_title(result.analyzers.get(p.check_id), p.check_id, p.findings),
                 "extent": fix_first.extent(p, checks), "anchor": rows_by_id.get(p.check_id, {}).get("anchor", "")}
                for p in g.parts[1:]]
        out.append({
            "rank": rank, "label": g.label, "classes": " ".join(g.classes) or "roster",
            "checks": " ".join(p.check_id for p in g.parts),
            "problem": check_title(a, head.check_id, head.findings), "extent": fix_first.extent(head, checks),
            "sentence": worst.get("sentence", ""), "advice": worst.get("advice", ""),
            "pictures": _key_pictures(result, worst), "worst": head.worst,
            "anchor": row.get("anchor", ""), "card": anchor(f"{head.check_id}-{head.worst.get('subject')}"),
            "also": also, "notes": notes_for(notes, list(g.classes), head.check_id)})
    return out


def _warn_groups(checks, classes, fail_groups, rows_by_id, analyzers, causes=fix_first.root_causes) -> list[dict]:
    """Warnings about classes no failure already names: one line per root cause."""
    failing = {c for g in fail_groups for c in g["classes"].split()}
    out = []
    for g in causes(checks, classes, status="warn"):
        if set(g.classes) & failing:
            continue
        head = g.head
        out.append({"label": g.label, "problem": analyzers.get(head.check_id).title if head.check_id in analyzers
                    else head.check_id, "check": head.check_id, "extent": fix_first.extent(head, checks),
                    "sentence": plain.sentence(head.worst, analyzers.get(head.check_id)),
                    "anchor": rows_by_id.get(head.check_id, {}).get("anchor", "")})
    return out


# --------------------------------------------------------------------------------------------------
# the page
# --------------------------------------------------------------------------------------------------

def build_context(result: AuditResult, history: list[dict] | None = None) -> dict:
    """Everything the template shows, as plain strings, numbers, lists and dicts (no numpy).
    `history`: earlier run summaries (readkit.report.history), oldest first, this run last."""
    report = result.report
    checks = report.get("checks", [])
    ids = _check_ids(result)
    by_id: dict = {}
    for c in checks:
        by_id.setdefault(c.get("id"), []).append(c)
    classes = _classes(result)
    notes = _notes(report)
    timings = report.get("timings") or {}
    check_rows = _verdict_rows(result, ids, by_id, notes, history)
    rows_by_id = {r["id"]: r for r in check_rows}
    sections, found = _sections(result, ids, by_id, classes, notes, check_rows)
    items = item_page.is_items_report(report)          # readkit items: groups by item, its own sections
    causes = item_page.root_causes if items else fix_first.root_causes
    groups = _fix_groups(result, checks, classes, found, rows_by_id, notes, causes)
    if items:
        item_page.add_key_renders(groups, result, KEY_PICTURE_PX)
    settings = report.get("settings") or {}
    return {
        "page_title": "readkit items" if items else "readkit audit",
        "items_page": item_page.context(result, found) if items else None,
        "check_rows": check_rows, "headline": headline(check_rows, len(groups)),
        "csp": CSP,
        "roster_name": str(report.get("roster") or "roster"), "roster_path": _roster_path(report),
        "schema": report.get("schema", ""), "status": report.get("status", "error"),
        "status_class": status_class(report.get("status", "error")),
        "overall_counts": [(s, n) for s, n in _counts(checks).items() if n],
        "baseline_counts": _baseline_counts(checks),
        "baseline_removed": len(report.get("baseline_removed") or []),
        "fix_groups": groups, "error_groups": fix_first.error_groups(checks),
        "warn_groups": _warn_groups(checks, classes, groups, rows_by_id, result.analyzers, causes),
        "check_ids": ids, "roster_notes": [f"{k}: {v}" for k, v in (notes.get("roster") or {}).items()],
        "class_rows": [] if items else _class_rows(result, ids, by_id, classes, notes),
        "lineup": [] if items else lineup.lineups(result.renders, classes, settings.get("thumbnail_px"),
                                                  result.backgrounds),
        "renders": (evidence_html.grid_model(ImageGrid.by_class(result.renders, "Renders per class and team",
                                                                max_px=RENDER_PX))
                    if result.renders and not items else None),
        "sections": sections, "history_runs": len(history or []),
        "timings": [(str(k), format_number(v)) for k, v in timings.items()] if isinstance(timings, dict) else [],
        "settings_json": _json(settings) if settings else "",
    }


class _TemplateCache(jinja2.FileSystemBytecodeCache):
    """jinja2's bytecode cache of the compiled templates (~0.04 s of compiling a page) in readkit's
    cache folder; jinja2 checks each entry against the template's source checksum. An entry that
    cannot be read or written only costs the compile: the page never fails for it."""

    def load_bytecode(self, bucket):
        try:
            super().load_bytecode(bucket)
        except Exception:                       # a damaged entry (any unpickling / unmarshalling error)
            bucket.reset()

    def dump_bytecode(self, bucket):
        try:
            super().dump_bytecode(bucket)
        except OSError:
            pass


def _template_cache() -> jinja2.BytecodeCache | None:
    """The bytecode cache (READKIT_NO_CACHE=1, or a folder that cannot be made: none)."""
    from reference_shading import geometry_cache

    if not geometry_cache.enabled():
        return None
    folder = geometry_cache.cache_root() / "templates"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return _TemplateCache(str(folder))


def _environment() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)), autoescape=True,
                              undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                              keep_trailing_newline=True, bytecode_cache=_template_cache())


def render_html(result: AuditResult, history: list[dict] | None = None) -> str:
    """The self-contained HTML report of an audit (module docstring); deterministic for the same input."""
    return _environment().get_template(TEMPLATE).render(**build_context(result, history))


def html_chunks(result: AuditResult, history: list[dict] | None = None):
    """render_html's text in the pieces the template yields them (a large page written as it is made)."""
    return _environment().get_template(TEMPLATE).generate(**build_context(result, history))
