"""report.json: build it from Measurements, keep it JSON-clean and deterministic, diff it, write it atomically.

The document follows the contract in ARCHITECTURE.md ("The contract other tools rely on"), schema
"readkit.report/1" (readkit/schema/report.schema.json):

    schema     "readkit.report/1"
    roster     the roster's name (string); roster_file: the roster file name, relative to itself
    status     pass | warn | fail | error  (overall_status)
    summary    per check id and overall: status, score (% of findings passing), mean finding score,
               counts per status (readkit.report.summary; what dashboards and `--json` read)
    checks     findings sorted by key; each: id, subject, team, view, value, unit, threshold
               (Threshold.to_dict or null), status, score (0-100 or null), accuracy, accuracy_method,
               reason (non-empty where not pass), details, key = subject::team::view::id
               ("-" for a missing team or view), and `baseline` (new|fixed|unchanged) when diffed
    timings    seconds per stage (the only part that differs between two runs of the same roster)
    settings   what produced it (quality, views, sizes, colour space, renders run, readkit version)
    baseline_removed   keys in the baseline that are gone now (only when diffed)

Determinism: floats are rounded to SIGNIFICANT_DIGITS significant digits, NaN and infinities become
null, numpy types become Python types, keys of `details` keep their insertion order (analyzers are
deterministic), checks are sorted by key.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from readkit.analyzers.base import STATUSES, Measurement
from readkit.files import write_atomic
from readkit.report.summary import build_summary

SCHEMA = "readkit.report/1"
SIGNIFICANT_DIGITS = 6
SCHEMA_PATH = Path(__file__).with_name("schema") / "report.schema.json"
BASELINE_MARKS = ("new", "fixed", "unchanged")


# ----------------------------------------------------------------------------------- JSON cleaning

def round_significant(x: float, digits: int = SIGNIFICANT_DIGITS) -> float:
    """x rounded to `digits` significant digits (0.0 stays 0.0; -0.0 becomes 0.0)."""
    if x == 0.0:
        return 0.0
    return float(f"{x:.{digits - 1}e}") + 0.0


def json_clean(obj, digits: int = SIGNIFICANT_DIGITS):
    """A JSON-able, deterministic copy of `obj`.

    dict -> dict with str keys; list/tuple/set -> list (sets sorted); numpy arrays and scalars ->
    Python lists/numbers; floats rounded to `digits` significant digits, non-finite -> None;
    Path -> str (posix); anything else that json cannot encode -> str(obj).
    """
    if obj is None or isinstance(obj, (str, bool)):
        return obj
    if isinstance(obj, dict):
        return {str(k): json_clean(v, digits) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_clean(v, digits) for v in obj]
    if isinstance(obj, (set, frozenset)):
        return [json_clean(v, digits) for v in sorted(obj, key=str)]
    if isinstance(obj, np.ndarray):
        return json_clean(obj.tolist(), digits)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        x = float(obj)
        return round_significant(x, digits) if math.isfinite(x) else None
    if isinstance(obj, Path):
        return obj.as_posix()
    return str(obj)


# ----------------------------------------------------------------------------------- findings

def default_reason(m: Measurement) -> str:
    """A reason for a non-pass finding that came without one: value, unit and the threshold."""
    if m.status == "error":
        return "error while measuring (no reason given)"
    if m.value is None:
        return "could not be measured"
    thr = m.threshold
    expect = "" if thr is None else f" (expected {'≥' if thr.higher_is_better else '≤'} {thr.good:g}, fails beyond {thr.poor:g})"
    return f"{m.value:.4g} {m.unit}{expect}"


def finding_dict(m: Measurement) -> dict:
    """One Measurement as a report.json check entry (JSON-clean)."""
    if m.status not in STATUSES:
        raise ValueError(f"finding {m.key}: status {m.status!r}: expected one of {', '.join(STATUSES)}")
    value = m.value if m.value is not None and np.isfinite(m.value) else None
    score = m.score if m.status not in ("error", "incomplete") else None
    reason = m.reason or ("" if m.status == "pass" else default_reason(m))
    return json_clean({
        "key": m.key,
        "id": m.check,
        "subject": m.subject,
        "team": m.team,
        "view": m.view,
        "value": value,
        "unit": m.unit or "",
        "threshold": m.threshold.to_dict() if m.threshold is not None else None,
        "metric": m.metric,
        "status": m.status,
        "score": score,
        "accuracy": m.accuracy,
        "accuracy_method": m.accuracy_method or "",
        "reason": reason,
        "details": m.details or {},
    })


def overall_status(checks: list[dict]) -> str:
    """error if any error entry, else fail if any fail, else warn if any warn or incomplete, else pass."""
    statuses = {c["status"] for c in checks}
    if "error" in statuses:
        return "error"
    if "fail" in statuses:
        return "fail"
    if statuses & {"warn", "incomplete"}:
        return "warn"
    return "pass"


def unique_keys(checks: list[dict]) -> list[dict]:
    """Make keys unique: a second finding with the same key gets "#2" appended to its key (and so on),
    in order, so that a diff can still pair them up. Returns the list (modified in place)."""
    seen: dict[str, int] = {}
    for c in checks:
        k = c["key"]
        n = seen.get(k, 0) + 1
        seen[k] = n
        if n > 1:
            c["key"] = f"{k}#{n}"
    return checks


def build_report(roster_name: str, roster_file: str, measurements: list[Measurement], timings: dict,
                 settings: dict, baseline: dict | None = None) -> dict:
    """The report.json document (see the module docstring); `baseline` is an earlier report dict."""
    checks = [finding_dict(m) for m in measurements]
    checks.sort(key=lambda c: (c["key"], json.dumps(c, sort_keys=True)))
    unique_keys(checks)
    checks.sort(key=lambda c: c["key"])
    report = {
        "schema": SCHEMA,
        "roster": str(roster_name),
        "roster_file": str(roster_file),
        "status": overall_status(checks),
        "summary": None,
        "checks": checks,
        "timings": json_clean({k: float(v) for k, v in timings.items()}, 4),
        "settings": json_clean(settings),
    }
    report["summary"] = json_clean(build_summary(checks, report["status"], (settings or {}).get("checks") or ()))
    if baseline is not None:
        apply_baseline(report, baseline)
    return report


# ----------------------------------------------------------------------------------- baselines

def baseline_mark(now: str, before: str | None) -> str:
    """new: fails now and did not fail before (or was absent); fixed: failed before and passes or
    warns now; unchanged: everything else."""
    if now == "fail" and before != "fail":
        return "new"
    if before == "fail" and now in ("pass", "warn"):
        return "fixed"
    return "unchanged"


def apply_baseline(report: dict, baseline: dict) -> dict:
    """Mark each finding of `report` against `baseline` (a report.json dict) and list the baseline
    keys that are gone as `baseline_removed` (sorted). Modifies and returns `report`."""
    before = {c["key"]: c["status"] for c in baseline.get("checks", [])}
    counts = dict.fromkeys(BASELINE_MARKS, 0)
    for c in report["checks"]:
        c["baseline"] = baseline_mark(c["status"], before.get(c["key"]))
        counts[c["baseline"]] += 1
    now = {c["key"] for c in report["checks"]}
    report["baseline_removed"] = sorted(k for k in before if k not in now)
    report["baseline"] = {"roster": baseline.get("roster"), **counts, "removed": len(report["baseline_removed"])}
    return report


# ----------------------------------------------------------------------------------- reading, writing

def load_report(path) -> dict:
    """Read an earlier report.json (e.g. for --baseline); ValueError naming the file when it is not one."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{path}: cannot read report ({exc.strerror or exc})") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not valid JSON (line {exc.lineno}: {exc.msg})") from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        found = doc.get("schema") if isinstance(doc, dict) else type(doc).__name__
        raise ValueError(f"{path}: schema: expected {SCHEMA!r}, found {found!r}")
    checks = doc.get("checks")
    if not isinstance(checks, list) or not all(isinstance(c, dict) and isinstance(c.get("key"), str)
                                               and isinstance(c.get("status"), str) for c in checks):
        raise ValueError(f"{path}: checks: expected a list of findings with key and status")
    return doc


def load_schema() -> dict:
    return json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))


def validate_report(report: dict) -> None:
    """Validate against readkit/schema/report.schema.json (needs jsonschema, a test extra);
    ValueError with the first problem's JSON path."""
    import jsonschema

    validator = jsonschema.Draft202012Validator(load_schema())
    errors = sorted(validator.iter_errors(report), key=lambda e: list(e.absolute_path))
    if errors:
        e = errors[0]
        where = "/".join(str(p) for p in e.absolute_path) or "(top)"
        raise ValueError(f"report.json: {where}: {e.message}")


def dumps_report(report: dict) -> str:
    """The report as text: UTF-8 JSON, 2-space indent, no NaN (ValueError if one slipped in), newline."""
    return json.dumps(report, indent=2, ensure_ascii=False, allow_nan=False) + "\n"


def write_report(report: dict, out_dir) -> Path:
    """DIR/report.json, atomically."""
    return write_atomic(Path(out_dir) / "report.json", dumps_report(report))


def strip_timings(report: dict) -> dict:
    """A copy of the report without `timings` (what two runs of the same roster must agree on)."""
    return {k: v for k, v in report.items() if k != "timings"}


__all__ = ["SCHEMA", "SIGNIFICANT_DIGITS", "apply_baseline", "baseline_mark", "build_report", "dumps_report",
           "finding_dict", "json_clean", "load_report", "overall_status",
           "round_significant", "strip_timings", "validate_report", "write_report"]
