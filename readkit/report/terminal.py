"""What `readkit audit` prints: the verdict table (stdout) and progress while it works (stderr).

verdict_table(report) is plain text, one row per check id:

    check                        pass warn fail  inc  err  worst
    <check id>                     17    0    1    0    0  scout red|blu front (fail, score 41)

"worst" is the finding with the worst status (error > fail > warn > incomplete), then the lowest
score; "-" when every finding passes. Roster names are printed as written (this is a terminal).
"""
from __future__ import annotations

import sys

_ORDER = {"error": 4, "fail": 3, "warn": 2, "incomplete": 1, "pass": 0}
_COLUMNS = (("pass", "pass"), ("warn", "warn"), ("fail", "fail"), ("incomplete", "inc"), ("error", "err"))


def where(c: dict) -> str:
    """'subject team view' of a report check entry, leaving out missing parts."""
    return " ".join(str(x) for x in (c.get("subject"), c.get("team"), c.get("view")) if x)


def worst_finding(checks: list[dict]) -> dict | None:
    """The worst non-pass finding (status rank, then lowest score, then key), or None if all pass."""
    bad = [c for c in checks if c["status"] != "pass"]
    if not bad:
        return None
    return min(bad, key=lambda c: (-_ORDER.get(c["status"], 0),
                                   c["score"] if c.get("score") is not None else 101.0, c["key"]))


def verdict_rows(report: dict) -> list[dict]:
    """Per check id (in order of first appearance): counts per status and the worst finding."""
    by_id: dict[str, list[dict]] = {}
    for c in report["checks"]:
        by_id.setdefault(c["id"], []).append(c)
    order = report.get("settings", {}).get("checks") or []
    ids = [i for i in order if i in by_id] + [i for i in by_id if i not in order]
    rows = []
    for cid in ids:
        cs = by_id[cid]
        counts = {s: sum(1 for c in cs if c["status"] == s) for s, _ in _COLUMNS}
        rows.append({"id": cid, **counts, "worst": worst_finding(cs)})
    return rows


def verdict_table(report: dict, out_dir=None) -> str:
    """The short verdict table (module docstring) plus an overall line and, if given, where it went."""
    rows = verdict_rows(report)
    width = max([len("check")] + [len(r["id"]) for r in rows])
    head = f"{'check':<{width}}  " + " ".join(f"{h:>4}" for _, h in _COLUMNS) + "  worst"
    lines = [head]
    for r in rows:
        w = r["worst"]
        if w is None:
            worst = "-"
        else:
            score = f", score {w['score']:.0f}" if w.get("score") is not None else ""
            worst = f"{where(w)} ({w['status']}{score})"
        lines.append(f"{r['id']:<{width}}  " + " ".join(f"{r[s]:>4}" for s, _ in _COLUMNS) + f"  {worst}")
    if not rows:
        lines.append("(no findings)")
    for d in report.get("diagnostics", []):       # what looks misread in the assets, warnings first
        if d["severity"] == "warning":
            lines.append(f"warning: {d['subject']}: {d['message']}")
    infos = [d for d in report.get("diagnostics", []) if d["severity"] != "warning"]
    if infos:
        lines.append(f"{len(infos)} asset note{'s' if len(infos) != 1 else ''} "
                     f"({', '.join(sorted({d['id'] for d in infos}))}): see the report")
    status = report["status"]
    extra = ""
    if "baseline" in report:
        b = report["baseline"]
        extra = f"; against baseline: {b.get('new', 0)} new, {b.get('fixed', 0)} fixed, {b.get('removed', 0)} removed"
    lines.append(f"{report.get('roster', '?')}: {status}{extra}")
    if out_dir is not None:
        lines.append(f"report: {out_dir}")
    return "\n".join(lines) + "\n"


class Progress:
    """A progress callback for run_audit: progress(stage, done, total, label); close() ends it.

    On a terminal, one line on `stream` (stderr) updated in place. Elsewhere (a CI log, a pipe), one
    line per stage as the stage starts ("readkit: render 1/72 scout red front"), so a long audit is
    never silent but a log does not get a line per item. enabled=False prints nothing."""

    def __init__(self, stream=None, enabled: bool | None = None, tty: bool | None = None):
        self.stream = stream if stream is not None else sys.stderr
        if tty is None:
            isatty = getattr(self.stream, "isatty", None)
            tty = bool(isatty and isatty())
        self.tty = tty
        self.enabled = True if enabled is None else enabled
        self._dirty = False
        self._stage = None

    def __call__(self, stage: str, done: int, total: int, label: str = "") -> None:
        if not self.enabled:
            return
        text = f"readkit: {stage} {done}/{total} {label}".rstrip()[:100]
        if not self.tty:
            if stage != self._stage:
                self._stage = stage
                self.stream.write(text + "\n")
                self.stream.flush()
            return
        self.stream.write("\r" + text.ljust(100))
        self.stream.flush()
        self._dirty = True

    def close(self) -> None:
        if self.enabled and self.tty and self._dirty:
            self.stream.write("\r" + " " * 100 + "\r")
            self.stream.flush()
            self._dirty = False


__all__ = ["Progress", "verdict_rows", "verdict_table", "worst_finding"]
