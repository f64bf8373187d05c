"""`readkit bench`: what accuracy costs in time (ANALYZERS.md "Accuracy and its cost").

The sweep changes one setting at a time from the roster's defaults (the "base"):

    height_px          analysis render height              64, 128, 256, 512
    spp                samples per pixel                   1, 4, 16
    silhouette_sizes   the largest (gallery) size          128, 256, 512 (the smaller sizes are kept)
    views              number of views                     1, 2, all of the roster's
    colour_space       perceptual space of the analyzers   cam16ucs, oklab, cielab
    threads            render threads                      1, all (0)

Each setting is a real audit (readkit.audit.run_audit) of a copy of the roster written with
readkit.inputs.roster_copy.reduced_roster into DIR/rosters/. The reference run takes the highest value of every
numeric axis at once (the base colour space and all threads); each run's report.json is kept
next to its roster copy. For each setting:

    time_s             wall time of run_audit
    stages             the report's timings (load, render.stage.*, analyze.*, report, total)
    errors[check]      over the findings present in both runs (paired by report key, numeric values):
                       mean_abs = mean |value − value_ref|, max_abs = max |value − value_ref|, n, and
                       max_over_tolerance = max |value − value_ref| / tolerance of that finding,
                       mean_over_tolerance = the mean of those ratios; max_score_error /
                       mean_score_error = |score − score_ref| in score points (0-100, the clipped
                       threshold curve) and status_changes = findings whose status differs
    coverage           fraction of the reference's numeric findings this run also measured

Tolerance of a finding: TOLERANCE_FRACTION (10 %) of |good − poor| of its threshold (a tenth of the
distance between a passing and a failing value), i.e. SCORE_TOLERANCE = 4 score points. A setting is
within tolerance when every check's max_score_error ≤ 4 points and its coverage is 1 (it measured
everything the reference did: fewer views are never "within tolerance"). The score error is the
value error seen through the clipped threshold curve: a value far beyond good (or poor), whose
verdict cannot change, only counts its move inside the graded range. The value errors (mean_abs,
max_abs, max_over_tolerance) are reported beside it: on the example roster they show that rim and
silhouette values are not converged at the defaults even where no verdict moves.

Recommendations (among the runs in the reference's colour space: another space is a different
measurement, shown for its cost, not a cheaper way to the same one): CI = the fastest setting within
tolerance (including a "combined" run of the
cheapest in-tolerance value of every numeric axis, run when it differs from the one-factor rows);
review = the most accurate (smallest worst max_over_tolerance of the values, then time) within
REVIEW_TIME_FACTOR (4x) the CI time. Output: DIR/bench.json, DIR/index.html (time-against-error plots per check,
Pareto front marked), the table on the terminal (readkit.commands.bench).
"""
from __future__ import annotations

import base64
import dataclasses
import html
import io
import json
import math
import time
from pathlib import Path
from typing import Callable

from readkit.analyzers import all_analyzers
from readkit.analyzers.base import PASS_SCORE, WARN_SCORE
from readkit.audit.run import run_audit
from readkit.inputs.roster import load_roster
from readkit.inputs.roster_copy import reduced_roster
from readkit.files import write_atomic
from readkit.report.json_report import json_clean, write_report

TOLERANCE_FRACTION = 0.10
SCORE_TOLERANCE = (PASS_SCORE - WARN_SCORE) * TOLERANCE_FRACTION   # score points between good and poor
REVIEW_TIME_FACTOR = 4.0
AXES = ("height_px", "spp", "silhouette_sizes", "views", "colour_space", "threads")
FULL_LEVELS = {"height_px": [64, 128, 256, 512], "spp": [1, 4, 16], "silhouette_sizes": [128, 256, 512],
               "views": [1, 2, 4], "colour_space": ["cam16ucs", "oklab", "cielab"], "threads": [1, 0]}
QUICK_LEVELS = {"height_px": [32, 64, 128], "spp": [1, 4, 16], "silhouette_sizes": [64, 128],
                "views": [1, 2], "colour_space": ["cam16ucs", "oklab", "cielab"], "threads": [1, 0]}
QUICK_CLASSES = 3
QUICK_BASE = {"height_px": 64, "spp": 4, "silhouette_sizes": 64, "views": 2}
NUMERIC_AXES = ("height_px", "spp", "silhouette_sizes", "views")   # higher = more accurate

Progress = Callable[[str], None]


# ----------------------------------------------------------------------------------- configurations

@dataclasses.dataclass(frozen=True)
class Config:
    """One audit configuration: the values of every axis (views as a count, silhouette_sizes as
    the largest size, threads 0 = all)."""

    height_px: int
    spp: int
    silhouette_sizes: int
    views: int
    colour_space: str
    threads: int

    def with_(self, axis: str, value) -> "Config":
        return dataclasses.replace(self, **{axis: value})

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def base_config(roster, overrides: dict | None = None) -> Config:
    """The roster's own settings as a Config, with `overrides` (axis -> value) applied."""
    q = roster.quality
    c = Config(height_px=q.height_px, spp=q.spp, silhouette_sizes=max(roster.silhouette_sizes),
               views=len(roster.views), colour_space=q.colour_space, threads=q.threads)
    for k, v in (overrides or {}).items():
        c = c.with_(k, v)
    return c


def reference_config(base: Config, levels: dict) -> Config:
    """The highest value of every numeric axis swept (the base's where not swept), base colour space,
    all threads."""
    c = base
    for axis in NUMERIC_AXES:
        if axis in levels:
            c = c.with_(axis, max(max(levels[axis]), getattr(base, axis)))
    return c.with_("threads", 0)


def pick_views(views: list[str], n: int) -> list[str]:
    """n of the roster's views, spread over its list: views[round(i * len / n)] for i < n
    (n >= len: all of them)."""
    if n >= len(views):
        return list(views)
    return [views[int(round(i * len(views) / n))] for i in range(max(1, n))]


def sizes_with_largest(sizes: list[int], largest: int) -> list[int]:
    """The roster's silhouette sizes with the largest replaced by `largest` (the smaller ones kept,
    and any at or above `largest` dropped)."""
    small = sorted(s for s in sizes if s < max(sizes))
    return sorted({*(s for s in small if s < largest), int(largest)}, reverse=True)


def write_variant(roster_path: Path, roster, config: Config, folder: Path, classes=None) -> Path:
    """A copy of the roster with `config` applied (readkit.inputs.roster_copy.reduced_roster), in `folder`."""
    def edit(doc):
        doc.setdefault("quality", {})["colour_space"] = config.colour_space
        doc["quality"]["threads"] = int(config.threads)

    return reduced_roster(roster_path, folder, classes=classes, views=pick_views(roster.views, config.views),
                          silhouette_sizes=sizes_with_largest(list(roster.silhouette_sizes), config.silhouette_sizes),
                          height_px=config.height_px, spp=config.spp, copy_meshes=False, edit=edit)


def timed_audit(path: Path) -> tuple[dict, float]:
    """(report, wall seconds) of readkit.audit.run_audit(path) without the accuracy pass (when the
    audit has one), so that the times are those of the measurements themselves. The report is
    also written next to the roster copy (report.json) for inspection."""
    t0 = time.perf_counter()
    result = run_audit(path, accuracy=False)
    wall = time.perf_counter() - t0
    write_report(result.report, Path(path).parent)
    return result.report, wall


# ----------------------------------------------------------------------------------- errors

def tolerance_of(check: dict) -> float | None:
    """TOLERANCE_FRACTION · |good − poor| of a report finding's threshold (None without one)."""
    thr = check.get("threshold")
    if not thr:
        return None
    return TOLERANCE_FRACTION * abs(float(thr["good"]) - float(thr["poor"]))


def numeric_findings(report: dict) -> dict[str, dict]:
    """key -> finding, for the findings with a finite numeric value."""
    return {c["key"]: c for c in report["checks"]
            if isinstance(c.get("value"), (int, float)) and math.isfinite(c["value"])}


def check_errors(report: dict, reference: dict) -> tuple[dict, float]:
    """(errors per check id, coverage) of `report` against `reference` (module docstring)."""
    ref = numeric_findings(reference)
    now = numeric_findings(report)
    diffs: dict[str, list[tuple[float, float | None, float | None, bool]]] = {}
    for key, r in ref.items():
        diffs.setdefault(r["id"], [])
        if key in now:
            n = now[key]
            ds = (abs(float(n["score"]) - float(r["score"]))
                  if n.get("score") is not None and r.get("score") is not None else None)
            diffs[r["id"]].append((abs(n["value"] - r["value"]), tolerance_of(r), ds, n.get("status") != r.get("status")))
    errors = {}
    for cid, d in sorted(diffs.items()):
        if not d:
            errors[cid] = {"mean_abs": None, "max_abs": None, "n": 0, "max_over_tolerance": None,
                           "mean_over_tolerance": None, "max_score_error": None, "mean_score_error": None,
                           "status_changes": 0}
            continue
        ratios = [e / t for e, t, _, _ in d if t]
        scores = [s for _, _, s, _ in d if s is not None]
        errors[cid] = {"mean_abs": sum(x[0] for x in d) / len(d), "max_abs": max(x[0] for x in d), "n": len(d),
                       "max_over_tolerance": max(ratios) if ratios else None,
                       "mean_over_tolerance": sum(ratios) / len(ratios) if ratios else None,
                       "max_score_error": max(scores) if scores else None,
                       "mean_score_error": sum(scores) / len(scores) if scores else None,
                       "status_changes": sum(1 for x in d if x[3])}
    matched = sum(1 for k in ref if k in now)
    return errors, (matched / len(ref) if ref else 1.0)


def within_tolerance(row: dict) -> bool:
    """Coverage 1 and, for every check, max_score_error ≤ SCORE_TOLERANCE (checks without scores pass)."""
    if row["coverage"] < 1.0:
        return False
    errs = row["errors"].values()
    return all(e["n"] > 0 for e in errs) and all(
        e.get("max_score_error") is None or e["max_score_error"] <= SCORE_TOLERANCE for e in errs)


def worst_ratio(row: dict, key: str = "max_over_tolerance") -> float:
    """The largest per-check `key` of a row (0 when none): how far from the reference its worst check is."""
    vals = [e.get(key) for e in row["errors"].values() if e.get(key) is not None]
    return max(vals) if vals else 0.0


def recommendation_note(rows: list[dict], i: int) -> str:
    """"" normally; when the pick is the reference itself, the closest cheaper run (smallest worst
    score error among the runs that measured every finding) and the check that keeps it out."""
    if rows[i]["setting"] != "reference":
        return ""
    best = None
    for r in rows:
        if r["setting"] == "reference" or r["coverage"] < 1.0:
            continue
        errs = [(e["max_score_error"], cid) for cid, e in r["errors"].items() if e.get("max_score_error") is not None]
        if errs and (best is None or max(errs)[0] < best[0]):
            best = (max(errs)[0], max(errs)[1], r)
    if best is None:
        return "no run cheaper than the reference measured every finding"
    err, cid, r = best
    return (f"no run cheaper than the reference is within tolerance; the closest, {r['setting']} = {r['value']} "
            f"({r['time_s']:.1f} s), is off by {err:.1f} score points on {cid}")


def recommend(rows: list[dict], colour_space: str | None = None) -> dict:
    """{"ci": row index or None, "review": row index or None} (module docstring). With
    `colour_space` (the reference's), rows in another space are shown but never recommended: a
    colour space defines what is measured (thresholds are calibrated in CAM16-UCS, and
    readkit.audit.accuracy holds it fixed for the same reason), it is not a precision setting."""
    ok = [i for i, r in enumerate(rows) if within_tolerance(r)
          and (colour_space is None or r.get("config", {}).get("colour_space", colour_space) == colour_space)]
    if not ok:
        return {"ci": None, "review": None}
    ci = min(ok, key=lambda i: (rows[i]["time_s"], worst_ratio(rows[i], "max_score_error")))
    budget = REVIEW_TIME_FACTOR * rows[ci]["time_s"]
    cand = [i for i in ok if rows[i]["time_s"] <= budget]
    review = min(cand, key=lambda i: (worst_ratio(rows[i]), rows[i]["time_s"]))
    return {"ci": ci, "review": review}


def pareto_front(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points (time, error) that no other point dominates (≤ in both, < in one),
    sorted by time."""
    front = []
    for i, (t, e) in enumerate(points):
        if not any((t2 <= t and e2 <= e) and (t2 < t or e2 < e) for j, (t2, e2) in enumerate(points) if j != i):
            front.append(i)
    return sorted(front, key=lambda i: points[i])


# ----------------------------------------------------------------------------------- the sweep

def sweep_plan(base: Config, levels: dict) -> list[tuple[str, object, Config]]:
    """(setting, value, Config) rows: "reference", "default", then each axis value (one at a time)."""
    rows = [("reference", "highest", reference_config(base, levels)), ("default", "roster", base)]
    for axis in AXES:
        for value in levels.get(axis, []):
            rows.append((axis, value, base.with_(axis, value)))
    return rows


def _slug(config: Config) -> str:
    c = config
    return f"h{c.height_px}_s{c.spp}_g{c.silhouette_sizes}_v{c.views}_{c.colour_space}_t{c.threads}"


def run_bench(roster_path, out_dir, *, quick: bool = False, levels: dict | None = None,
              classes: list[str] | None = None, base: dict | None = None,
              progress: Progress | None = None) -> dict:
    """Run the sweep and write DIR/bench.json and DIR/index.html; returns the bench document.

    quick: QUICK_LEVELS on the first QUICK_CLASSES classes from QUICK_BASE. `levels` (axis -> values),
    `classes`, `base` (axis -> value) override the presets (tests use a tiny sweep).
    """

    roster_path = Path(roster_path)
    out_dir = Path(out_dir)
    roster = load_roster(roster_path)
    if levels is None:
        levels = QUICK_LEVELS if quick else FULL_LEVELS
    if quick and classes is None:
        classes = roster.class_names[:QUICK_CLASSES]
    if quick and base is None:
        base = QUICK_BASE
    unknown = [a for a in levels if a not in AXES]
    if unknown:
        raise ValueError(f"bench levels: unknown setting {unknown[0]!r} (known: {', '.join(AXES)})")
    if "views" in levels:
        levels = {**levels, "views": sorted({min(int(n), len(roster.views)) for n in levels["views"]})}
    b = base_config(roster, base)
    plan = sweep_plan(b, levels)
    runs: dict[Config, tuple[dict, float]] = {}
    t_start = time.perf_counter()

    def run(config: Config):
        if config not in runs:
            if progress:
                progress(f"bench: run {len(runs) + 1} ({_slug(config)})")
            path = write_variant(roster_path, roster, config, out_dir / "rosters" / _slug(config), classes)
            runs[config] = timed_audit(path)
        return runs[config]

    ref_report, _ = run(plan[0][2])
    rows = []
    for setting, value, config in plan:
        rows.append(make_row(setting, value, config, *run(config), ref_report))

    # the combined candidate: the cheapest in-tolerance value of every numeric axis
    combined = b
    for axis in NUMERIC_AXES + ("threads",):
        ok = [r for r in rows if r["setting"] == axis and within_tolerance(r)]
        if ok:
            combined = combined.with_(axis, min(ok, key=lambda r: r["time_s"])["config"][axis])
    if combined not in [c for _, _, c in plan]:
        rows.append(make_row("combined", "cheapest in tolerance per axis", combined, *run(combined), ref_report))

    rec = recommend(rows, plan[0][2].colour_space)
    doc = {
        "schema": "readkit.audit.bench/1",
        "roster": roster.name,
        "roster_file": roster_path.name,
        "classes": classes or roster.class_names,
        "quick": bool(quick),
        "base": b.to_dict(),
        "reference": plan[0][2].to_dict(),
        "levels": levels,
        "tolerance": {"fraction_of_good_minus_poor": TOLERANCE_FRACTION, "score_points": SCORE_TOLERANCE,
                      "per_check": tolerances(ref_report)},
        "rows": rows,
        "recommended": {k: (None if i is None else {"row": i, "setting": rows[i]["setting"], "value": rows[i]["value"],
                                                    "config": rows[i]["config"], "time_s": rows[i]["time_s"],
                                                    "note": recommendation_note(rows, i)})
                        for k, i in rec.items()},
        "review_time_factor": REVIEW_TIME_FACTOR,
        "total_s": time.perf_counter() - t_start,
    }
    doc = json_clean(doc, 6)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_atomic(out_dir / "bench.json", json.dumps(doc, indent=2, ensure_ascii=False, allow_nan=False) + "\n")
    write_atomic(out_dir / "index.html", bench_html(doc))
    return doc


def tolerances(reference: dict) -> dict[str, list[float]]:
    """check id -> the distinct finding tolerances (one per threshold metric), from the reference."""
    out: dict[str, set] = {}
    for c in numeric_findings(reference).values():
        t = tolerance_of(c)
        if t is not None:
            out.setdefault(c["id"], set()).add(round(t, 9))
    return {k: sorted(v) for k, v in sorted(out.items())}


def make_row(setting: str, value, config: Config, report: dict, wall: float, reference: dict) -> dict:
    """One bench.json row (module docstring)."""
    errors, coverage = check_errors(report, reference)
    row = {"setting": setting, "value": value, "config": config.to_dict(), "time_s": wall,
           "stages": dict(report.get("timings", {})), "errors": errors, "coverage": coverage}
    row["within_tolerance"] = within_tolerance(row)
    return row


# ----------------------------------------------------------------------------------- presentation

def stage_groups(stages: dict) -> dict[str, float]:
    """The report timings grouped for the table: load (+ geometry), visibility (rays + primary +
    shadow rays), shading (setup, shade, resolve), analyze, report."""
    g = lambda *ks: sum(float(stages.get(k, 0.0)) for k in ks)  # noqa: E731
    return {"load": g("load", "render.geometry"),
            "visibility": g("render.stage.rays", "render.stage.visibility", "render.stage.shadows"),
            "shading": g("render.stage.setup", "render.stage.shade", "render.stage.resolve"),
            "analyze": g("analyze"), "report": g("report")}


def _fmt_ratio(e: dict) -> str:
    r = e.get("max_over_tolerance")
    if e.get("n", 0) == 0:
        return "-"
    return "n/a" if r is None else f"{r:.2f}"


def _fmt_score(e: dict) -> str:
    r = e.get("max_score_error")
    if e.get("n", 0) == 0:
        return "-"
    return "n/a" if r is None else f"{r:.1f}"


def quick_label(doc: dict) -> str:
    """For a --quick document: what was reduced (classes, settings), so that nothing reads as the
    roster's defaults; "" for a full run."""
    if not doc.get("quick"):
        return ""
    return (f"QUICK RUN — a reduced sweep, not the roster's own settings: classes {', '.join(doc['classes'])}; "
            f"base {describe(doc['base'])}; levels "
            + "; ".join(f"{k} {', '.join(map(str, v))}" for k, v in doc["levels"].items())
            + ". Its recommendation holds for this quick run only.")


def _base_words(doc: dict) -> str:
    return "the quick run's reduced base" if doc.get("quick") else "the roster's defaults"


def table(doc: dict) -> str:
    """The terminal table: one line per row — time, stage groups, per check max |Δ| / tolerance;
    a --quick run says so first."""
    checks = list(doc["tolerance"]["per_check"]) or sorted({c for r in doc["rows"] for c in r["errors"]})
    registry = all_analyzers()
    heads = [registry[c].label if c in registry else c[:8] for c in checks]
    lines = [f"{'setting':<18}{'value':>16}{'time_s':>8}{'vis':>6}{'shade':>6}{'anal':>6}  "
             + "".join(f"{h:>7}" for h in heads) + "  cover  ok"]
    if doc.get("quick"):
        lines.insert(0, quick_label(doc))
    rec = {v["row"]: k for k, v in doc["recommended"].items() if v}
    for i, r in enumerate(doc["rows"]):
        g = stage_groups(r["stages"])
        value = r["value"] if not isinstance(r["value"], str) or len(r["value"]) <= 16 else r["value"][:15] + "…"
        mark = " <- " + " & ".join(k for k, v in doc["recommended"].items() if v and v["row"] == i) if i in rec else ""
        lines.append(f"{r['setting']:<18}{str(value):>16}{r['time_s']:>8.2f}{g['visibility']:>6.1f}"
                     f"{g['shading']:>6.1f}{g['analyze']:>6.1f}  "
                     + "".join(f"{_fmt_score(r['errors'].get(c, {})):>7}" for c in checks)
                     + f"  {r['coverage']:5.2f}  {'yes' if r['within_tolerance'] else 'no '}{mark}")
    lines.append(f"error columns: max |score − reference score| in points over the check's findings; tolerance "
                 f"{doc['tolerance']['score_points']:g} points = {doc['tolerance']['fraction_of_good_minus_poor']:.0%} of "
                 "|good − poor|; ok = every check within it and every finding measured")
    for k, v in doc["recommended"].items():
        if v:
            lines.append(f"recommended for {k}: {v['setting']} = {v['value']} -> {describe(v['config'])} ({v['time_s']:.1f} s)"
                         + (" [quick run only]" if doc.get("quick") else "")
                         + (f"\n  note: {v['note']}" if v.get("note") else ""))
        else:
            lines.append(f"recommended for {k}: none within tolerance")
    return "\n".join(lines) + "\n"


def describe(config: dict) -> str:
    return (f"height_px {config['height_px']}, spp {config['spp']}, largest silhouette {config['silhouette_sizes']} px, "
            f"{config['views']} views, {config['colour_space']}, threads {config['threads'] or 'all'}")


def plot_points(doc: dict, check: str) -> list[dict]:
    """One point per distinct run for a check's plot: time_s, error (max |Δ value|), label (the first
    row's name for that configuration), complete (coverage 1). Rows that share a run share a point."""
    points: dict[str, dict] = {}
    for r in doc["rows"]:
        e = r["errors"].get(check)
        if not (e and e["n"] and e["max_abs"] is not None):
            continue
        key = json.dumps(r["config"], sort_keys=True)
        if key in points:
            continue
        label = r["setting"] if r["setting"] in ("reference", "default", "combined") else f"{r['setting']}={r['value']}"
        points[key] = {"time_s": float(r["time_s"]), "error": float(e["max_abs"]), "label": label,
                       "complete": r["coverage"] >= 1.0}
    return list(points.values())


def plot_png(doc: dict, check: str) -> bytes:
    """Time (s) against max |Δ value| for one check: a point per run (grey: did not measure every
    finding), the Pareto front of the complete runs joined and circled, the tolerance dashed."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = plot_points(doc, check)
    fig, ax = plt.subplots(figsize=(6.0, 3.6), dpi=90)
    if pts:
        positive = [p["error"] for p in pts if p["error"] > 0]
        floor = (min(positive) / 10.0) if positive else 1e-6
        for p in pts:
            p["y"] = max(p["error"], floor)
            ax.scatter([p["time_s"]], [p["y"]], s=18, zorder=3, color="#4a6fa5" if p["complete"] else "#bbbbbb")
            ax.annotate(p["label"], (p["time_s"], p["y"]), fontsize=6, xytext=(3, 3), textcoords="offset points")
        complete = [p for p in pts if p["complete"]]
        front = [complete[i] for i in pareto_front([(p["time_s"], p["y"]) for p in complete])]
        ax.plot([p["time_s"] for p in front], [p["y"] for p in front], "-o", color="#c0392b", mfc="none", ms=9,
                lw=1.2, label="Pareto front", zorder=2)
        tols = doc["tolerance"]["per_check"].get(check)
        if tols:
            ax.axhline(min(tols), color="#888", ls="--", lw=0.8, label=f"value tolerance {min(tols):.3g}")
        ax.set_yscale("log")
        ax.legend(fontsize=7, loc="upper right")
    ax.set_xlabel("wall time (s)")
    ax.set_ylabel("max |value − reference|\n(0 drawn at the bottom)", fontsize=8)
    ax.set_title(check, fontsize=9)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def bench_html(doc: dict) -> str:
    """A self-contained page: recommendations, the table, one time-against-error plot per check."""
    e = html.escape
    checks = list(doc["tolerance"]["per_check"]) or sorted({c for r in doc["rows"] for c in r["errors"]})
    rec_items = "".join(
        f"<li><b>{e(k)}</b>: " + (e(f"{v['setting']} = {v['value']}: {describe(v['config'])} ({v['time_s']:.1f} s)"
                                    + (f". Note: {v['note']}" if v.get("note") else ""))
                                  if v else "none within tolerance") + "</li>"
        for k, v in doc["recommended"].items())
    head = "".join(f"<th>{e(c)}<br><small>max|Δ| (×tol); score pts</small></th>" for c in checks)
    body = []
    for r in doc["rows"]:
        cells = []
        for c in checks:
            er = r["errors"].get(c, {})
            if not er.get("n"):
                cells.append("<td>-</td>")
            else:
                cells.append(f"<td>{er['max_abs']:.3g} ({_fmt_ratio(er)}); {_fmt_score(er)}</td>")
        g = stage_groups(r["stages"])
        body.append(f"<tr class=\"{'ok' if r['within_tolerance'] else 'no'}\"><td>{e(str(r['setting']))}</td>"
                    f"<td>{e(str(r['value']))}</td><td>{r['time_s']:.2f}</td><td>{g['visibility']:.2f}</td>"
                    f"<td>{g['shading']:.2f}</td><td>{g['analyze']:.2f}</td>{''.join(cells)}"
                    f"<td>{r['coverage']:.2f}</td></tr>")
    plots = "".join(
        f"<figure><img alt=\"{e(c)}: time against error\" src=\"data:image/png;base64,"
        f"{base64.b64encode(plot_png(doc, c)).decode('ascii')}\"><figcaption>{e(c)}</figcaption></figure>"
        for c in checks)
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>readkit bench: {e(doc['roster'])}</title>
<style>body{{font:14px system-ui,sans-serif;margin:2em;max-width:75em}}table{{border-collapse:collapse}}
td,th{{border:1px solid #ccc;padding:2px 6px;text-align:right}}tr.ok td{{background:#eef8ee}}
figure{{display:inline-block;margin:0.5em}}</style></head><body>
<h1>What accuracy costs in time: {e(doc['roster'])}{' (quick run)' if doc.get('quick') else ''}</h1>
{f'<p><strong>{e(quick_label(doc))}</strong></p>' if doc.get('quick') else ''}
<p>Each row is one audit with one setting changed from {_base_words(doc)} ({e(describe(doc['base']))}),
compared with a reference run at the highest settings ({e(describe(doc['reference']))}).
Error = max |value − reference| over the findings of a check; in brackets that error over the finding's
tolerance ({doc['tolerance']['fraction_of_good_minus_poor']:.0%} of |good − poor| of its threshold); then the
largest score change in points (tolerance {doc['tolerance']['score_points']:g} points, the same 10 % through the
clipped threshold curve). Green rows: every check within the score tolerance, every finding measured.</p>
<h2>Recommended{' for this quick run only' if doc.get('quick') else ''}</h2><ul>{rec_items}</ul>
<p>CI: the fastest row within tolerance. Review: the most accurate row within {doc['review_time_factor']:g}× the CI time.</p>
<h2>Settings</h2>
<table><tr><th>setting</th><th>value</th><th>time (s)</th><th>visibility</th><th>shading</th><th>analyze</th>{head}<th>coverage</th></tr>
{''.join(body)}</table>
<h2>Time against error</h2>{plots}
</body></html>
"""


__all__ = ["AXES", "Config", "FULL_LEVELS", "QUICK_LEVELS", "SCORE_TOLERANCE", "TOLERANCE_FRACTION", "base_config", "bench_html",
           "check_errors", "make_row", "pareto_front", "pick_views", "recommend", "reference_config",
           "run_bench", "sizes_with_largest", "stage_groups", "sweep_plan", "table", "tolerance_of",
           "within_tolerance"]
