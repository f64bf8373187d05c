"""Analysis: each check run once over the frames, graded once with the thresholds that apply to each
subject (readkit.analyzers.base.Grading); a check that raises becomes one error finding."""
from __future__ import annotations

from readkit.analyzers.base import Grading, Inputs, Measurement
from readkit.messages import one_line


def error_finding(check: str, subject: str, reason: str, team=None, view=None) -> Measurement:
    return Measurement(check, subject, team, view, None, "", None, "error", reason=reason)


def run_analyzer(analyzer, inputs: Inputs, roster=None, refuted: dict | None = None) -> list[Measurement]:
    """Run one analyzer, graded once: with the roster's Grading (its [thresholds] and each class's
    own), or the analyzer's defaults when `roster` is None. An exception becomes one error finding
    for the check (subject "roster", reason = the exception's one line). `refuted` (subject ->
    assumption -> why, from readkit.inputs.diagnostics.blocked): a subject's finding is "incomplete",
    with that reason, when the analyzer relies on an assumption the subject's asset refutes."""
    grading = roster.grading(analyzer) if roster is not None else Grading(analyzer.thresholds)
    try:
        found = list(analyzer.run(inputs, grading))
    except (KeyboardInterrupt, SystemExit, MemoryError):
        raise
    except Exception as exc:
        return [error_finding(analyzer.id, "roster",
                              f"{analyzer.id} failed: {type(exc).__name__}: {one_line(exc)}")]
    for m in found:
        why = [r for a, r in (refuted or {}).get(m.subject, {}).items() if a in analyzer.assumes]
        if why and m.status != "error":
            m.status, m.reason = "incomplete", why[0]
        elif m.reason and m.subject in grading.subjects and m.threshold is not None:
            t = m.threshold
            m.reason = f"{m.reason}; graded with {m.subject}'s own thresholds (good {t.good:g}, poor {t.poor:g})"
    return found
