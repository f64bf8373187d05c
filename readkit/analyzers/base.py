"""What every analyzer shares: its declaration, the frames it reads, and the Measurements it returns.

An analyzer is one module that defines ``ANALYZER = Analyzer(...)`` and is registered by one line in
``readkit/analyzers/__init__.py``. Its ``run(inputs, thresholds)`` is a pure function of the frames.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from reference_shading.plan import Needs

STATUSES = ("pass", "warn", "fail", "incomplete", "error")


@dataclass(frozen=True)
class Threshold:
    """Two points that grade a value, in the spirit of Lighthouse's scoring curves.

    `good` scores 90 (pass from there on), `poor` scores 50 (fail beyond it); linear between and
    beyond, clipped to 0–100. Works for either direction: higher_is_better follows from good > poor.
    """

    good: float
    poor: float

    def __post_init__(self):
        if not (np.isfinite(self.good) and np.isfinite(self.poor)) or self.good == self.poor:
            raise ValueError(f"threshold good={self.good} poor={self.poor}: need two different finite values")

    @property
    def higher_is_better(self) -> bool:
        return self.good > self.poor

    def score(self, value: float) -> float:
        s = 50.0 + 40.0 * (value - self.poor) / (self.good - self.poor)
        return float(np.clip(s, 0.0, 100.0))

    def status(self, value: float) -> str:
        if value is None or not np.isfinite(value):
            return "incomplete"
        s = self.score(value)
        return "pass" if s >= 90.0 else ("warn" if s >= 50.0 else "fail")

    def to_dict(self) -> dict:
        return {"good": self.good, "poor": self.poor,
                "direction": "higher_is_better" if self.higher_is_better else "lower_is_better"}


@dataclass
class Frame:
    """One image of one subject, from the reference shader or from a plain RGBA file.

    rgb: (H,W,3) linear RGB float (straight alpha). alpha: (H,W) in [0,1].
    labels: (H,W) int part index (-1 background) or None; label_names: names of those indices.
    roles: role -> label names counted as that role ("feet", "legs", "waist", "chest", "weapon", ...).
    aovs: exact per-pixel data when rendered ("ndotl" (H,W,L), "albedo", "normal", "ndotv", ...);
    empty for images. Row 0 is the top of the picture.
    """

    rgb: np.ndarray
    alpha: np.ndarray
    labels: np.ndarray | None = None
    label_names: list[str] = field(default_factory=list)
    roles: dict[str, list[str]] = field(default_factory=dict)
    aovs: dict[str, np.ndarray] = field(default_factory=dict)
    source: str = "render"          # "render" or "image"
    key_light: int = 0              # index into aovs["ndotl"] of the key light

    @property
    def mask(self) -> np.ndarray:
        return np.asarray(self.alpha) >= 0.5

    def role_mask(self, role: str) -> np.ndarray | None:
        """Pixels whose label is one of the role's labels; None when the frame has no labels."""
        if self.labels is None:
            return None
        names = self.roles.get(role, [role])
        ids = [i for i, n in enumerate(self.label_names) if n in names]
        labels = np.asarray(self.labels)
        if labels.dtype.kind in "iu" and len(ids) <= 8:
            hit = np.zeros(labels.shape, bool)      # np.isin for a few integer ids, one == per id
            for i in ids:
                hit |= labels == i
            return hit & self.mask
        return np.isin(labels, ids) & self.mask


@dataclass
class Inputs:
    """Everything an audit hands the analyzers, keyed the way findings are keyed.

    frames: (class, team, view) -> Frame (shaded, at the analysis resolution).
    silhouettes: (class, view, size_px) -> bool mask (coverage only).
    thumbnails: (class, team, view) -> Frame at gameplay size, when rendered.
    settings: quality settings that produced them (resolution, spp, colour space ...).
    """

    frames: dict[tuple[str, str, str], Frame] = field(default_factory=dict)
    silhouettes: dict[tuple[str, str, int], np.ndarray] = field(default_factory=dict)
    thumbnails: dict[tuple[str, str, str], Frame] = field(default_factory=dict)
    teams: list[str] = field(default_factory=lambda: ["red", "blu"])
    settings: dict = field(default_factory=dict)

    @property
    def colour_space(self) -> str:
        return self.settings.get("colour_space", "cam16ucs")


@dataclass
class Measurement:
    check: str
    subject: str                     # class name, or "a|b" for a pair
    team: str | None
    view: str | None
    value: float | None
    unit: str
    threshold: Threshold | None
    status: str                      # one of STATUSES
    accuracy: float | None = None    # estimated absolute error of `value`, same unit
    accuracy_method: str = ""
    reason: str = ""                 # why not pass / why incomplete; empty on pass
    details: dict = field(default_factory=dict)   # JSON-able numbers that explain the value
    evidence: dict = field(default_factory=dict)  # images (np arrays) and plot data for the HTML report

    @property
    def key(self) -> str:
        return f"{self.subject}::{self.team or '-'}::{self.view or '-'}::{self.check}"

    @property
    def score(self) -> float | None:
        if self.threshold is None or self.value is None or not np.isfinite(self.value):
            return None
        return self.threshold.score(self.value)


def measure(check, subject, team, view, value, unit, threshold, reason_if_bad="", **kw) -> Measurement:
    """A Measurement graded by its threshold; non-finite values become "incomplete" with a reason."""
    if value is None or not np.isfinite(value):
        return Measurement(check, subject, team, view, None, unit, threshold, "incomplete",
                           reason=kw.pop("reason", "") or reason_if_bad or "could not be measured", **kw)
    status = threshold.status(float(value)) if threshold is not None else "pass"
    reason = kw.pop("reason", "")
    if status != "pass" and not reason:
        reason = reason_if_bad
    return Measurement(check, subject, team, view, float(value), unit, threshold, status, reason=reason, **kw)


def incomplete(check, subject, team, view, unit, reason, threshold=None, **kw) -> Measurement:
    return Measurement(check, subject, team, view, None, unit, threshold, "incomplete", reason=reason, **kw)


@dataclass(frozen=True)
class Analyzer:
    id: str
    title: str                     # what passing means, e.g. "Teams read apart at a glance"
    failure_title: str             # e.g. "RED and BLU are too close to tell apart"
    explanation: str               # one paragraph for the report
    needs: Needs                   # what it needs from a render (the plan renders only that)
    thresholds: dict[str, Threshold]
    run: Callable[[Inputs, dict[str, Threshold]], list[Measurement]]
    works_on_images: bool = True   # can run on a plain RGBA image (+ optional label map)
    needs_silhouettes: bool = False
