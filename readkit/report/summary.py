"""Per-check and overall summary of report findings: the one place the verdict numbers come from.

report.json's `summary`, the HTML report's rings and `readkit audit --json` all read this, so a
dashboard and the page never disagree.

The rule (issue 17: a ring never contradicts its status):

    status   the worst status of the check's findings (base.STATUS_RANK: error > fail > warn >
             incomplete > pass); null when it has none
    score    the share of its findings that pass, in % (0–100, rounded to one decimal), so
             "94" beside FAIL reads "94 % of the findings pass", never "this check passes";
             null when it has none
    counts   findings per status (every status listed, zeros included)

The ring shows `score` and is drawn in the colour of `status`, not of a score band.
`mean_finding_score` is the mean of the findings' own 0–100 scores (base.Threshold.score), kept
for trends; it is not what the ring shows.
"""
from __future__ import annotations

import math

from readkit.analyzers.base import STATUSES, worst_status


def counts_by_status(checks: list[dict]) -> dict[str, int]:
    out = dict.fromkeys(STATUSES, 0)
    for c in checks:
        st = c.get("status", "error")
        out[st] = out.get(st, 0) + 1
    return out


def pass_share(checks: list[dict]) -> float | None:
    """100 × (passing findings) / (findings), one decimal; None for no findings."""
    if not checks:
        return None
    return round(100.0 * sum(1 for c in checks if c.get("status") == "pass") / len(checks), 1)


def mean_finding_score(checks: list[dict]) -> float | None:
    s = [float(c["score"]) for c in checks
         if isinstance(c.get("score"), (int, float)) and math.isfinite(c["score"])]
    return round(sum(s) / len(s), 1) if s else None


def summarize(checks: list[dict]) -> dict:
    """{status, score, mean_finding_score, findings, counts} of some findings (module docstring)."""
    return {"status": worst_status(c.get("status", "error") for c in checks),
            "score": pass_share(checks), "mean_finding_score": mean_finding_score(checks),
            "findings": len(checks), "counts": counts_by_status(checks)}


def check_order(checks: list[dict], ids=()) -> list[str]:
    """`ids` first (e.g. the analyzers run, in registry order), then any other id in report order."""
    return list(dict.fromkeys([*ids, *(c.get("id") for c in checks)]))


def build_summary(checks: list[dict], overall_status: str, ids=()) -> dict:
    """report.json's `summary`: {"overall": {...summarize, status: the report's status}, "checks":
    {id: summarize(its findings)}} with checks in `check_order`."""
    by_id: dict[str, list[dict]] = {}
    for c in checks:
        by_id.setdefault(c.get("id"), []).append(c)
    per = {cid: summarize(by_id.get(cid, [])) for cid in check_order(checks, ids)}
    return {"overall": {**summarize(checks), "status": overall_status}, "checks": per}


def summary_document(report: dict) -> dict:
    """What `readkit audit --json` prints: the roster, its status and the summary (not every finding)."""
    summary = report.get("summary") or build_summary(report.get("checks", []), report.get("status", "error"))
    out = {"schema": report.get("schema"), "roster": report.get("roster"), "status": report.get("status"),
           "summary": summary}
    if "baseline" in report:
        out["baseline"] = report["baseline"]
    return out


__all__ = ["build_summary", "check_order", "counts_by_status", "mean_finding_score", "pass_share",
           "summarize", "summary_document"]
