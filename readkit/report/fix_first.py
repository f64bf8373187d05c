""""Fix these first": a report's failing findings grouped by root cause, most severe first.

One planted flaw — the BLU pyro in RED's clothes — fails every view, both CVD variants and the
roster-wide closest pair: a dozen findings, one thing to fix. The grouping (no check id is named):

1. Within one check, failing findings are joined into one group when they name the same classes:
   a finding names its subject's classes ("sniper|spy" names both) and the roster classes its
   reason mentions by name ("sniper's silhouette is 0.000 from spy's" names sniper and spy). The
   same set, not a chain: "scout (taunt) is 0.000 from sniper" and "sniper is 0.000 from spy" are
   two problems (a pose and a mesh) though both name sniper, as a root cause is class × problem.
2. A roster-level finding (subject "roster") joins the group of that check holding the worst failure
   among the classes its reason names; it is a group of its own only when none of them fails.
3. Groups of different checks naming exactly the same classes merge: one asset, several symptoms
   (the demoman's black shadows also flatten its chest contrast). The check with the most severe
   failure heads the group. Groups naming no class (the roster as a whole: a base painted the
   wrong warmth, a world's stray hues) name no shared asset, so they stay one per check.
4. Severity: the lowest score among a group's failures (unclipped, so that of two findings at
   score 0 the one further beyond its threshold counts as worse; unscored counts as 0), then the
   number of failures, then the classes' roster order.

Errors (a subject that could not be audited) are grouped by subject, apart from the failures.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field

from readkit.report import plain


def subject_classes(subject) -> list[str]:
    if subject in (None, "", "roster"):
        return []
    return [s for s in str(subject).split("|") if s]


def mentioned(text: str, classes) -> list[str]:
    """The classes named in `text` as whole words (roster order)."""
    text = str(text or "")
    return [c for c in classes if re.search(rf"(?<![\w-]){re.escape(c)}(?![\w-])", text)]


def severity_score(check: dict) -> float:
    """How bad a finding is, lower worse: its score, and below 0 where the clipped score hides how
    far beyond its threshold it is — 50 + 40 × (value − poor) / (good − poor), unclipped
    (base.Threshold.score without the clip); 0 when it has no value or threshold."""
    t, v = check.get("threshold") or {}, check.get("value")
    good, poor = t.get("good"), t.get("poor")
    if isinstance(v, (int, float)) and isinstance(good, (int, float)) and isinstance(poor, (int, float)) and good != poor:
        return 50.0 + 40.0 * (float(v) - poor) / (good - poor)
    s = check.get("score")
    return float(s) if isinstance(s, (int, float)) else 0.0


@dataclass
class Part:
    """One check's share of a root cause."""
    check_id: str
    findings: list[dict] = field(default_factory=list)

    @property
    def worst(self) -> dict:
        return min(self.findings, key=lambda c: (severity_score(c), str(c.get("key"))))

    @property
    def severity(self) -> tuple:
        return (severity_score(self.worst), -len(self.findings))


@dataclass
class Group:
    classes: tuple[str, ...]            # the classes it names (empty: the roster as a whole)
    parts: list[Part] = field(default_factory=list)

    @property
    def label(self) -> str:
        return " and ".join(self.classes) if self.classes else "the roster"

    @property
    def findings(self) -> list[dict]:
        return [c for p in self.parts for c in p.findings]

    @property
    def severity(self) -> tuple:
        return min(p.severity for p in self.parts)

    @property
    def head(self) -> Part:
        return min(self.parts, key=lambda p: p.severity)


def _check_groups(check_id: str, failing: list[dict], classes: list[str]) -> list[Group]:
    own = [c for c in failing if subject_classes(c.get("subject"))]
    roster = [c for c in failing if not subject_classes(c.get("subject"))]
    names = list(dict.fromkeys([*classes, *(s for c in own for s in subject_classes(c.get("subject")))]))
    by_set: dict = {}
    for c in own:
        named = {*subject_classes(c.get("subject")), *mentioned(c.get("reason"), names)}
        by_set.setdefault(frozenset(named), []).append(c)
    groups = [Group(tuple(n for n in names if n in key), [Part(check_id, cs)]) for key, cs in by_set.items()]
    for c in roster:
        hits = [g for g in groups if set(mentioned(c.get("reason"), names)) & set(g.classes)]
        if hits:
            min(hits, key=lambda g: g.severity).parts[0].findings.append(c)
        else:
            groups.append(Group((), [Part(check_id, [c])]))
    return groups


def root_causes(checks: list[dict], classes=(), status: str = "fail") -> list[Group]:
    """The findings of `status` grouped by root cause, most severe first (module docstring).
    `classes`: the roster's classes in order (names mentioned in reasons are matched against them
    and the subjects' own classes)."""
    classes = list(classes)
    by_id: dict = {}
    for c in checks:
        if c.get("status") == status:
            by_id.setdefault(c.get("id"), []).append(c)
    merged: dict = {}
    for cid, failing in by_id.items():
        for g in _check_groups(cid, failing, classes):
            key = frozenset(g.classes) if g.classes else ("roster", cid)
            if key in merged:
                merged[key].parts.extend(g.parts)
            else:
                merged[key] = g
    rank = {c: i for i, c in enumerate(classes)}
    groups = list(merged.values())
    for g in groups:
        g.parts.sort(key=lambda p: p.severity)
    groups.sort(key=lambda g: (g.severity, [rank.get(c, len(rank)) for c in g.classes]))
    return groups


def error_groups(checks: list[dict]) -> list[dict]:
    """{subject, label, reasons, checks} per subject with an error finding, in report order."""
    out: dict = {}
    for c in checks:
        if c.get("status") != "error":
            continue
        subject = str(c.get("subject"))
        g = out.setdefault(subject, {"subject": subject, "label": plain.subject_label(subject),
                                     "reasons": [], "checks": []})
        if c.get("reason") and c["reason"] not in g["reasons"]:
            g["reasons"].append(str(c["reason"]))
        if c.get("id") not in g["checks"]:
            g["checks"].append(c.get("id"))
    return list(out.values())


def extent(part: Part, all_checks: list[dict]) -> str:
    """"4 of 4 views" / "2 of 8 renders" / "1 finding": how widely the part's check fails for its
    classes, counted over the same check's findings of those classes and metrics."""
    mine = part.findings
    subjects = {c.get("subject") for c in mine}
    metrics = {c.get("metric") for c in mine}
    peers = [c for c in all_checks if c.get("id") == part.check_id and c.get("subject") in subjects
             and c.get("metric") in metrics]
    views = [c.get("view") for c in mine if c.get("view")]
    if views:
        every = {c.get("view") for c in peers if c.get("view")}
        return f"{len(set(views))} of {len(every)} view{'s' if len(every) != 1 else ''}"
    n = len(mine)
    return f"{n} finding{'s' if n != 1 else ''}"


__all__ = ["Group", "Part", "error_groups", "extent", "mentioned", "root_causes", "severity_score", "subject_classes"]
