"""What an audit produces, handed from the audit (readkit.audit) to the writers (JSON, HTML, terminal).

`report` is exactly the JSON document of the contract (readkit.report.json_report);
everything else is for people (the renders, and each finding's evidence: readkit.analyzers.evidence),
never written to report.json.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from readkit.analyzers.base import Measurement

@dataclass
class AuditResult:
    report: dict                                   # the report.json document
    measurements: list[Measurement]                # every finding, with its evidence
    renders: dict[tuple[str, str, str], np.ndarray] = field(default_factory=dict)      # (class, team, view) -> RGBA uint8 sRGB
    analyzers: dict = field(default_factory=dict)             # id -> Analyzer (titles, explanations) for the report
    backgrounds: dict[str, np.ndarray] = field(default_factory=dict)   # environment name -> (H,W,3) uint8 sRGB

    @property
    def status(self) -> str:
        return self.report["status"]

    def exit_code(self, fail_on: str = "any") -> int:
        """0 nothing fails, 1 a check fails (or only new failures with fail_on="new"), 2 input errors."""
        checks = self.report["checks"]
        if any(c["status"] == "error" for c in checks):
            return 2
        failing = [c for c in checks if c["status"] == "fail"]
        if fail_on == "new":
            failing = [c for c in failing if c.get("baseline") in (None, "new")]
        return 1 if failing else 0
