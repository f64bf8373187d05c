"""Threshold assertions for a studio's own tests (docs/testing.md has an example).

    from readkit.testing import assert_reads
    assert_reads("art/roster.toml", ids=["<check id>", ...], min_score=80)

Use the pytest fixtures with ``pytest_plugins = ["readkit.testing"]`` in a conftest.py:

- ``roster_audit``: session-scoped factory; ``roster_audit(path)`` runs the audit of that roster
  once per test session and returns the cached AuditResult afterwards.
- ``audit_fixture(path)``: makes a session-scoped fixture for one roster
  (``roster = audit_fixture("art/roster.toml")`` at module level of a conftest or test file).

`reduced_roster(...)` writes a smaller, faster copy of a roster (fewer classes, views, sizes, lower
resolution) for quick tests and CI smoke runs.
"""
from __future__ import annotations

from pathlib import Path

from readkit.audit.result import AuditResult
from readkit.inputs.roster_copy import reduced_roster  # noqa: F401  (a helper for studios' tests)

PASSING = ("pass", "warn")
_CACHE: dict = {}


# ----------------------------------------------------------------------------------- running audits

def cached_audit(path, only=None, cache: dict | None = None) -> AuditResult:
    """run_audit(path, only=only), once per (resolved path, only) in `cache` (default: this module's)."""
    from readkit.audit import run_audit

    cache = _CACHE if cache is None else cache
    only_key = None if only is None else (only if isinstance(only, str) else ",".join(only))
    key = (str(Path(path).resolve()), only_key)
    if key not in cache:
        cache[key] = run_audit(path, only=only)
    return cache[key]


def report_of(report_or_roster) -> dict:
    """The report.json dict of an AuditResult, a report dict, a report.json path, or a roster path
    (which is audited, cached)."""
    if isinstance(report_or_roster, AuditResult):
        return report_or_roster.report
    if isinstance(report_or_roster, dict):
        if "checks" not in report_or_roster:
            raise ValueError("report: expected a readkit report dict with 'checks'")
        return report_or_roster
    path = Path(report_or_roster)
    if path.suffix.lower() == ".json":
        from readkit.report.json_report import load_report
        return load_report(path)
    return cached_audit(path).report


# ----------------------------------------------------------------------------------- assertions

def describe_finding(c: dict, min_score: float | None = None) -> str:
    """One line naming the check, subject, team, view, value with unit, threshold, score (and the
    min_score it is below, if given and below), status and reason."""
    where = " ".join(f"{k} {c[k]}" for k in ("team", "view") if c.get(k))
    value = "no value" if c.get("value") is None else f"{c['value']:g} {c.get('unit', '')}".rstrip()
    thr = c.get("threshold")
    if thr:
        sign = "≥" if thr.get("direction") == "higher_is_better" else "≤"
        threshold = f"threshold good {sign} {thr['good']:g}, poor {thr['poor']:g}"
    else:
        threshold = "no threshold"
    score = "score -" if c.get("score") is None else f"score {c['score']:.0f}"
    if min_score is not None and c.get("score") is not None and c["score"] < min_score:
        score += f", below min_score {min_score:g}"
    reason = f": {c['reason']}" if c.get("reason") else ""
    return (f"{c['id']}: {c['subject']}{' ' + where if where else ''}: {value} ({threshold}; {score}) "
            f"is {c['status']}{reason}")


def failing_findings(report: dict, ids=None, min_score=None, statuses=PASSING) -> list[dict]:
    """Findings of the checks `ids` (all when None) whose status is not in `statuses` or whose score
    is below `min_score` (findings without a score — no threshold — are judged by status only)."""
    ids = [ids] if isinstance(ids, str) else ids
    chosen = [c for c in report["checks"] if ids is None or c["id"] in ids]
    bad = []
    for c in chosen:
        if c["status"] not in statuses:
            bad.append(c)
        elif min_score is not None and c.get("score") is not None and c["score"] < min_score:
            bad.append(c)
    return bad


def assert_reads(report_or_roster, ids=None, min_score=None, statuses=PASSING) -> dict:
    """Assert that the roster reads: every finding of the checks `ids` (default all) has a status in
    `statuses` (default pass or warn) and, when `min_score` is given, a score of at least min_score.

    report_or_roster: AuditResult, report dict, path to a report.json, or path to a roster (audited
    once per session and cached). Raises AssertionError whose message has one line per failing
    finding (describe_finding), and when an id in `ids` has no finding at all. Returns the report.
    """
    report = report_of(report_or_roster)
    ids_list = [ids] if isinstance(ids, str) else (None if ids is None else list(ids))
    problems = []
    if ids_list is not None:
        present = {c["id"] for c in report["checks"]}
        for cid in ids_list:
            if cid not in present:
                problems.append(f"{cid}: no findings in the report of {report.get('roster', '?')} "
                                f"(was the check run? see --only / the roster's checks)")
    bad = failing_findings(report, ids_list, min_score, statuses)
    problems += [describe_finding(c, min_score) for c in bad]
    if problems:
        want = f"status in {tuple(statuses)}" + (f" and score ≥ {min_score:g}" if min_score is not None else "")
        n = len([c for c in report["checks"] if ids_list is None or c["id"] in ids_list])
        head = f"{report.get('roster', '?')}: {len(bad)} of {n} findings do not read ({want}):"
        raise AssertionError("\n".join([head] + [f"  {p}" for p in problems]))
    return report


# ----------------------------------------------------------------------------------- pytest fixtures

try:
    import pytest
except ImportError:          # assert_reads works without pytest; the fixtures need it
    pytest = None

if pytest is not None:
    @pytest.fixture(scope="session")
    def roster_audit():
        """Session-scoped factory: roster_audit(path, only=None) -> AuditResult, cached per path."""
        cache: dict = {}

        def run(path, only=None) -> AuditResult:
            return cached_audit(path, only=only, cache=cache)
        return run


def audit_fixture(path, *, only=None, scope: str = "session"):
    """A pytest fixture (default session-scoped) whose value is the AuditResult of the roster at
    `path` (relative paths resolved against the current directory when the fixture first runs)."""
    if pytest is None:
        raise RuntimeError("audit_fixture needs pytest")

    @pytest.fixture(scope=scope)
    def _audit():
        return cached_audit(path, only=only)
    return _audit


__all__ = ["assert_reads", "audit_fixture", "cached_audit", "describe_finding", "failing_findings",
           "reduced_roster", "report_of"] + (["roster_audit"] if pytest is not None else [])
